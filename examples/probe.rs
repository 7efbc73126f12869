use basins::model::*;
fn main() {
    let sys = System::new(3, Sizes::Mono).unwrap();
    let args: Vec<String> = std::env::args().collect();
    let preset = if args.len() > 1 && args[1] == "ref" { Preset::Reference } else { Preset::Fast };
    let p = preset.protocol();
    let t = std::time::Instant::now();
    let mut tot = 0;
    for k in 0..4 {
        let init = [0.1 + 0.2 * k as f64, 0.3, 0.2, 0.6, 0.45, 0.85];
        let r = find_packing(&sys, &p, &init);
        tot += r.md_steps;
        let a = classify::analyze(&sys, &r.positions, r.phi);
        println!("{:?} phi={:.7} vn={:e} comp={} md={} stable={} rat={} pos={:?}", r.status, r.phi, r.v_per_n, r.compression_steps, r.md_steps, a.stable, a.n_rattlers(), r.positions);
    }
    let e = t.elapsed().as_secs_f64();
    println!("{:.3}s, {:.3e} steps/s", e, tot as f64 / e);
}
