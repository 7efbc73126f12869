use basins::model::*;
fn main() {
    let sys = System::new(3, Sizes::Mono).unwrap();
    let args: Vec<String> = std::env::args().collect();
    let b: f64 = args[1].parse().unwrap();
    let k: f64 = args[2].parse().unwrap();
    let p = Protocol { b_tilde: b, k_tol: k, dphi: 1e-3, ..Protocol::default() };
    let init = [0.7, 0.3, 0.2, 0.6, 0.45, 0.85];
    let t = std::time::Instant::now();
    let r = find_packing(&sys, &p, &init);
    let a = classify::analyze(&sys, &r.positions, r.phi);
    println!("{:?} phi={:.7} vn={:e} comp={} md={} stable={} rat={} spec={:?} pos={:?} {:.2}s", r.status, r.phi, r.v_per_n, r.compression_steps, r.md_steps, a.stable, a.n_rattlers(), a.spectrum, r.positions, t.elapsed().as_secs_f64());
}
