//! One census start under a preset: the first run's cost and end state, then
//! the resolved result (docs/accuracy.md, "Saddles at the prestress scale").
//!
//! ```sh
//! cargo run --release --example saddle_trace -- 100 quick 0,1
//! cargo run --release --example saddle_trace -- 100 descent 0,1
//! ```
//!
//! Arguments: N (bidisperse), preset, comma-separated census sample indices,
//! and optionally the census seed (default 1, the census default). One core
//! per start. `SADDLE_TRACE_ROUNDS=1` prints each round's end,
//! `SADDLE_TRACE_CHUNK=STEPS` the state every STEPS MD steps of a round.

use basins::Choice;
use basins::model::FinderOptions;
use basins::model::classify::{analyze, force_imbalance};
use basins::model::contact::Contact;
use basins::model::descent::{all_disk_spectrum, unstable_modes};
use basins::model::finder::Finder;
use basins::model::saddle::{Next, Resolution};
use basins::model::sampling::random_start;
use basins::model::{Preset, RunResult, Sizes, System};

fn describe(system: &System, r: &RunResult) -> String {
    let a = analyze(system, &r.positions, r.phi);
    let modes = unstable_modes(system, &r.positions, r.phi).map_or(0, |(m, _)| m.len());
    format!(
        "{} phi {:.9} V/N {:.3e}, {} MD steps: {} contacts, backbone {}, {} rattlers, {modes} unstable modes, net force {:.1e} of the mean pair force, MS {}",
        r.status.name(),
        r.phi,
        r.v_per_n,
        r.md_steps,
        a.contacts.len(),
        a.backbone.len(),
        a.n_rattlers(),
        force_imbalance(system, &r.positions, r.phi).map_or(0.0, |f| f.0),
        a.stable
    )
}

/// What an unstable end state is made of: each disk's contacts (walls
/// named) and the lowest eigenvalues of the all-disk dynamical matrix,
/// relative to the largest.
fn anatomy(system: &System, r: &RunResult) -> String {
    let a = analyze(system, &r.positions, r.phi);
    let n = system.n();
    let mut touching = vec![Vec::new(); n];
    for c in &a.contacts {
        match *c {
            Contact::Pair { i, j } => {
                touching[i].push(j.to_string());
                touching[j].push(i.to_string());
            }
            Contact::Wall { i, wall } => touching[i].push(format!("{wall:?}")),
        }
    }
    let values = all_disk_spectrum(system, &r.positions, r.phi);
    let lowest: Vec<String> = values.iter().take(6).map(|v| format!("{v:.2e}")).collect();
    let (imbalance, worst) = force_imbalance(system, &r.positions, r.phi).unwrap_or((0.0, 0));
    let disks: Vec<String> = touching
        .iter()
        .enumerate()
        .map(|(i, t)| format!("{i}: {}", t.join(" ")))
        .collect();
    format!(
        "contacts by disk [{}]; lowest eigenvalues / largest: {}; largest net force {:.2e} of the mean pair force (disk {worst})",
        disks.join("; "),
        lowest.join(" "),
        imbalance
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: saddle_trace N PRESET SAMPLE[,SAMPLE...] [SEED]";
    let (n, preset, samples, seed) = match &args[..] {
        [_, n, preset, samples] => (n, preset, samples, 1),
        [_, n, preset, samples, seed] => (n, preset, samples, seed.parse()?),
        _ => return Err(usage.into()),
    };
    let n: usize = n.parse()?;
    let preset = Preset::from_name(preset).ok_or(usage)?;
    let system = System::new(n, Sizes::Bi)?;
    let mut protocol = preset.protocol();
    // SADDLE_RETRIES=K: the preset with K retries (to see what more rounds do).
    if let Ok(k) = std::env::var("SADDLE_RETRIES") {
        protocol.saddle_retries = k.parse()?;
    }
    for sample in samples.split(',') {
        let sample: u64 = sample.parse()?;
        let start = random_start(n, seed, sample);
        let clock = std::time::Instant::now();
        let options = FinderOptions::default();
        let mut finder = Finder::with_options(&system, &protocol, &start, options);
        finder.advance(u64::MAX);
        let first = finder.result();
        println!("sample {sample} first run: {}", describe(&system, &first));
        // The resolution's rounds one by one (what `resolve` runs).
        let mut resolution = Resolution::new(&start);
        let mut result = first;
        let mut round = 0;
        let resolved = loop {
            match resolution.next(&system, &protocol, options, result) {
                Next::Done(done) => break done,
                Next::Retry(mut finder) => {
                    // SADDLE_TRACE_CHUNK=STEPS: where the round's steps go,
                    // a line per STEPS MD steps.
                    match std::env::var("SADDLE_TRACE_CHUNK") {
                        Ok(chunk) => {
                            let chunk: u64 = chunk.parse()?;
                            while finder.advance(chunk) > 0 {
                                let r = finder.result();
                                println!(
                                    "    {:.3e} MD steps, {} compression steps: phi {:.12} V/N {:.3e}",
                                    r.md_steps as f64, r.compression_steps, r.phi, r.v_per_n
                                );
                            }
                        }
                        Err(_) => {
                            finder.advance(u64::MAX);
                        }
                    }
                    result = finder.result();
                    round += 1;
                    if std::env::var_os("SADDLE_TRACE_ROUNDS").is_some() {
                        println!("  round {round}: {}", describe(&system, &result));
                    }
                }
            }
        };
        println!(
            "sample {sample} resolved ({:.1} s): {}",
            clock.elapsed().as_secs_f64(),
            describe(&system, &resolved)
        );
        if !analyze(&system, &resolved.positions, resolved.phi).stable {
            println!("  {}", anatomy(&system, &resolved));
        }
    }
    Ok(())
}
