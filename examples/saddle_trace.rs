//! One census start under a preset: the first run's cost and end state, then
//! the resolved result (docs/accuracy.md, "Saddles at the prestress scale").
//!
//! ```sh
//! cargo run --release --example saddle_trace -- 100 quick 0,1
//! cargo run --release --example saddle_trace -- 100 descent 0,1
//! ```
//!
//! Arguments: N (bidisperse), preset, comma-separated census sample indices
//! (seed 1, the census default). One core per start.

use basins::Choice;
use basins::model::classify::analyze;
use basins::model::finder::{Finder, FinderOptions};
use basins::model::saddle::{resolve, unstable_modes};
use basins::model::sampling::random_start;
use basins::model::{Preset, RunResult, Sizes, System};

fn describe(system: &System, r: &RunResult) -> String {
    let a = analyze(system, &r.positions, r.phi);
    let modes = unstable_modes(system, &r.positions, r.phi).map_or(0, |(m, _)| m.len());
    format!(
        "{} phi {:.9} V/N {:.3e}, {} MD steps: {} contacts, backbone {}, {} rattlers, {modes} unstable modes, MS {}",
        r.status.name(),
        r.phi,
        r.v_per_n,
        r.md_steps,
        a.contacts.len(),
        a.backbone.len(),
        a.n_rattlers(),
        a.stable
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: saddle_trace N PRESET SAMPLE[,SAMPLE...]";
    let [_, n, preset, samples] = &args[..] else {
        return Err(usage.into());
    };
    let n: usize = n.parse()?;
    let preset = Preset::from_name(preset).ok_or(usage)?;
    let system = System::new(n, Sizes::Bi)?;
    let protocol = preset.protocol();
    for sample in samples.split(',') {
        let sample: u64 = sample.parse()?;
        let start = random_start(n, 1, sample);
        let clock = std::time::Instant::now();
        let options = FinderOptions::default();
        let mut finder = Finder::with_options(&system, &protocol, &start, options);
        finder.advance(u64::MAX);
        let first = finder.result();
        println!("sample {sample} first run: {}", describe(&system, &first));
        let resolved = resolve(&system, &protocol, options, &start, first);
        println!(
            "sample {sample} resolved ({:.1} s): {}",
            clock.elapsed().as_secs_f64(),
            describe(&system, &resolved)
        );
    }
    Ok(())
}
