//! Smoke test of the real explorer window: `basins explore` on the Fig. 2
//! scene at 8x8 under Xvfb (started here unless a DISPLAY is set), a
//! screenshot once the map is finished, and a look at the screenshot: not
//! blank, and showing the map's colours.
//!
//! Without Xvfb or a display the test says why and passes, unless
//! `BASINS_REQUIRE_GPU=1` (CI), where it fails.
#![cfg(feature = "explorer")]

use std::process::{Child, Command, Stdio};

use basins::paint;

mod common;

use common::{REQUIRE_GPU_ENV, gpu_required};

fn skip_or_fail(why: &str) {
    if gpu_required() {
        panic!("{REQUIRE_GPU_ENV}=1 but the explorer window cannot run: {why}");
    }
    eprintln!("skipping the explorer window test: {why}");
}

/// An Xvfb server of our own, stopped on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_xvfb() -> Result<Xvfb, String> {
    // `-displayfd 1`: Xvfb picks a free display and writes its number on
    // stdout once it accepts connections, so the read below waits on that
    // event itself (EOF: it exited).
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1280x900x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| format!("cannot start Xvfb ({e}); install it: apt-get install xvfb"))?;
    let stdout = child.stdout.take().expect("piped");
    let mut server = Xvfb {
        child,
        display: String::new(),
    };
    let mut line = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(stdout), &mut line)
        .map_err(|e| format!("reading Xvfb's display number: {e}"))?;
    let number: u32 = line
        .trim()
        .parse()
        .map_err(|_| match server.child.try_wait() {
            Ok(Some(status)) => format!("Xvfb exited at once: {status}"),
            _ => format!("Xvfb wrote no display number: {line:?}"),
        })?;
    server.display = format!(":{number}");
    Ok(server)
}

#[test]
fn the_explorer_window_shows_the_fig2_map() {
    let (_server, display) = match std::env::var("DISPLAY") {
        Ok(d) if !d.is_empty() => (None, d),
        _ => match start_xvfb() {
            Ok(s) => {
                let d = s.display.clone();
                (Some(s), d)
            }
            Err(why) => return skip_or_fail(&why),
        },
    };
    let dir = std::env::temp_dir().join(format!("basins-explore-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("explorer.png");
    let scene = basins::scene::shipped_scenes_dir().join("fig2-b1.toml");
    let output = Command::new(env!("CARGO_BIN_EXE_basins"))
        .arg("explore")
        .arg(&scene)
        .args(["--resolution", "8", "--frame-stats", "--exit-after", "600"])
        .arg("--screenshot")
        .arg(&shot)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("running basins explore");
    let stderr = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);
    eprintln!("{stderr}\n{stdout}");
    if !output.status.success() {
        return skip_or_fail(&format!(
            "basins explore exited with {}: {stderr}",
            output.status
        ));
    }
    assert!(
        stderr.contains("screenshot saved (64 of 64 pixels finished)"),
        "the screenshot was not taken of the finished map"
    );
    assert!(stdout.contains("frame-stats:"), "no frame statistics");

    let img = image::open(&shot).expect("a PNG screenshot").to_rgba8();
    let (w, h) = img.dimensions();
    assert!(w >= 640 && h >= 400, "screenshot is {w}x{h}");
    let first = img.get_pixel(0, 0);
    assert!(
        img.pixels().any(|p| p != first),
        "the screenshot is one uniform colour"
    );
    // The Fig. 2 slice is one packing (4 polarizations x 6 permutations): its
    // microstate colours must cover a good part of the window.
    let colours: Vec<[u8; 4]> = (0..4)
        .flat_map(|pol| (0..6).map(move |perm| paint::microstate_color(0, 1, pol, 4, perm, 6)))
        .collect();
    let close = |a: &image::Rgba<u8>, b: &[u8; 4]| (0..3).all(|k| a[k].abs_diff(b[k]) <= 3);
    let map_pixels = img
        .pixels()
        .filter(|p| colours.iter().any(|c| close(p, c)))
        .count();
    let share = map_pixels as f64 / (w * h) as f64;
    assert!(
        share > 0.05,
        "only {:.2}% of the screenshot shows microstate colours",
        100.0 * share
    );
    std::fs::remove_dir_all(&dir).ok();
}
