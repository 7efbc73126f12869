//! Quick timing of the CPU finder on four Fig. 2 starts (fast preset).
use basins::model::*;
fn main() {
    let sys = System::new(3, Sizes::Mono).unwrap();
    let p = Preset::Fast.protocol();
    let t = std::time::Instant::now();
    let mut tot = 0;
    for k in 0..4 {
        let init = [0.1 + 0.2 * k as f64, 0.3, 0.2, 0.6, 0.45, 0.85];
        let r = find_packing(&sys, &p, &init);
        tot += r.md_steps;
        println!(
            "{:?} phi={:.7} md={} pos={:?}",
            r.status, r.phi, r.md_steps, r.positions
        );
    }
    let e = t.elapsed().as_secs_f64();
    println!("{:.3}s, {:.3e} steps/s", e, tot as f64 / e);
}
