//! Nothing finished is lost: outputs are checked before any work, a map
//! killed with SIGKILL resumes from its records to the uninterrupted CSV byte
//! for byte, and SIGTERM (SLURM's preemption) flushes records and exits 143
//! for maps and censuses alike. These run the real `basins` binary.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn basins() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_basins"));
    // The CPU engine on one thread: deterministic, and light on CI's 2 cores.
    c.env_remove("WGPU_BACKEND");
    c
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("basins-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The Fig. 2 slice at 6 x 6 with `fast` on one CPU thread (a few seconds).
fn map_args(dir: &Path, csv: &str, extra: &[&str]) -> Vec<String> {
    sized_map_args(dir, csv, 6, extra)
}

fn sized_map_args(dir: &Path, csv: &str, side: u32, extra: &[&str]) -> Vec<String> {
    let side = side.to_string();
    let mut args: Vec<String> = [
        "map",
        "--width",
        &side,
        "--height",
        &side,
        "--backend",
        "cpu",
        "--threads",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push("--data".into());
    args.push(dir.join(csv).display().to_string());
    args.push("-o".into());
    args.push(dir.join(format!("{csv}.png")).display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn run(args: &[String]) -> Output {
    basins().args(args).output().expect("basins runs")
}

fn records_lines(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

/// Start `args`, wait until its records file holds `lines` lines (header
/// included), then send `signal`; return the child's exit.
fn interrupt_after(args: &[String], records: &Path, lines: usize, signal: &str) -> Output {
    let child: Child = basins()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("basins starts");
    let deadline = Instant::now() + Duration::from_secs(300);
    while records_lines(records) < lines {
        assert!(Instant::now() < deadline, "no records after 300 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
    child.wait_with_output().expect("basins ends")
}

#[test]
fn a_bad_output_path_fails_before_any_trajectory_runs() {
    let dir = scratch("badpath");
    let records = dir.join("map.jsonl");
    let mut args = map_args(&dir, "map.csv", &["--records"]);
    args.push(records.display().to_string());
    // -o into a folder that does not exist: refused before the records file
    // (opened before the first trajectory) is even created.
    let o = args.iter().position(|a| a == "-o").unwrap();
    args[o + 1] = "/nonexistent-basins-folder/map.png".into();
    let out = run(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("/nonexistent-basins-folder") && stderr.contains("before any work"),
        "{stderr}"
    );
    assert!(
        !records.exists(),
        "the map started before refusing its output"
    );
    // The same for a census's --json.
    let out = basins()
        .args(["census", "--n", "3", "--samples", "4", "--backend", "cpu"])
        .args(["--json", "/nonexistent-basins-folder/c.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--json"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_map_killed_with_sigkill_resumes_to_the_uninterrupted_csv() {
    let dir = scratch("sigkill");
    let whole = run(&map_args(&dir, "whole.csv", &[]));
    let stderr = String::from_utf8_lossy(&whole.stderr);
    assert!(whole.status.success(), "{stderr}");
    // A long job says what it will cost before it starts.
    assert!(
        stderr.contains("plan: 36 pixels") && stderr.contains("estimated"),
        "{stderr}"
    );

    let records = dir.join("map.jsonl");
    let mut args = map_args(&dir, "resumed.csv", &["--batch", "2", "--records"]);
    args.push(records.display().to_string());
    // Header plus two batches of two pixels on file, then SIGKILL.
    let killed = interrupt_after(&args, &records, 5, "-KILL");
    assert!(!killed.status.success());
    let on_file = records_lines(&records) - 1;
    assert!((4..36).contains(&on_file), "{on_file} pixels on file");
    assert!(
        !dir.join("resumed.csv").exists(),
        "a killed map wrote its CSV"
    );

    let resumed = run(&args);
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    assert!(stderr.contains("resuming after"), "{stderr}");
    let a = std::fs::read(dir.join("whole.csv")).unwrap();
    let b = std::fs::read(dir.join("resumed.csv")).unwrap();
    assert!(a == b, "the resumed CSV differs from the uninterrupted one");
    assert_eq!(records_lines(&records), 37, "every pixel once on file");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sigterm_flushes_records_and_exits_143_for_map_and_census() {
    let dir = scratch("sigterm");
    let records = dir.join("map.jsonl");
    let mut args = map_args(&dir, "part.csv", &["--batch", "2", "--records"]);
    args.push(records.display().to_string());
    let out = interrupt_after(&args, &records, 3, "-TERM");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{stderr}");
    assert!(
        stderr.contains("run the same command to resume"),
        "{stderr}"
    );
    // What was written is whole: every line after the header is a record.
    let text = std::fs::read_to_string(&records).unwrap();
    for line in text.lines().skip(1) {
        assert!(
            line.starts_with('{') && line.ends_with('}'),
            "torn line {line}"
        );
    }

    let census_records = dir.join("census.jsonl");
    let census: Vec<String> = [
        "census",
        "--n",
        "3",
        "--samples",
        "40",
        "--batch",
        "2",
        "--backend",
        "cpu",
        "--threads",
        "1",
        "--preset",
        "fast",
        "--records",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([census_records.display().to_string()])
    .collect();
    let out = interrupt_after(&census, &census_records, 3, "-TERM");
    assert_eq!(
        out.status.code(),
        Some(143),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn map_records_of_another_map_are_refused() {
    let dir = scratch("other");
    let records = dir.join("map.jsonl");
    let mut args = sized_map_args(&dir, "a.csv", 2, &["--records"]);
    args.push(records.display().to_string());
    assert!(run(&args).status.success());
    let mut other = args.clone();
    other.extend(["--b-tilde".into(), "0.5".into()]);
    let out = run(&other);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("holds a different map"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A grid that cannot fit is refused up front with the number it needed.
#[test]
fn a_map_too_large_for_memory_is_refused_with_its_size() {
    let out = basins()
        .args([
            "map", "--width", "8192", "--height", "8192", "--scale", "64",
        ])
        .args([
            "-o",
            &std::env::temp_dir()
                .join("basins-never.png")
                .display()
                .to_string(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("67108864 pixels need about"), "{stderr}");
}

/// `basins continue` killed inside its first value resumes from its records
/// folder to the uninterrupted series: the same fractions, matrices and maps.
#[test]
fn a_continuation_killed_with_sigkill_resumes_to_the_uninterrupted_series() {
    let dir = scratch("continue");
    let args = |out: &str| -> Vec<String> {
        [
            "continue",
            "--width",
            "6",
            "--height",
            "6",
            "--vary",
            "b_tilde=0.3,3",
            "--backend",
            "cpu",
            "--threads",
            "1",
            "--batch",
            "2",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([dir.join(out).display().to_string()])
        .collect()
    };
    let whole = run(&args("whole"));
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let records = dir.join("resumed/records/records-00-b_tilde=0.3.jsonl");
    let killed = interrupt_after(&args("resumed"), &records, 5, "-KILL");
    assert!(!killed.status.success());
    assert!(!dir.join("resumed/fractions.csv").exists());
    let resumed = run(&args("resumed"));
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert!(resumed.status.success(), "{stderr}");
    assert!(stderr.contains("resuming after"), "{stderr}");
    for file in [
        "fractions.csv",
        "tipping.json",
        "catalogue.json",
        "map-00-b_tilde=0.3.csv",
        "map-01-b_tilde=3.csv",
    ] {
        let a = std::fs::read(dir.join("whole").join(file)).unwrap();
        let b = std::fs::read(dir.join("resumed").join(file)).unwrap();
        assert!(
            a == b,
            "the resumed {file} differs from the uninterrupted one"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
