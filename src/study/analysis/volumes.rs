//! Distances and volumes in configuration space `R^(2N)`: the distance
//! `l` of an end state from its start, ball and shell volumes, the core
//! volume of Method 1.

/// `|a - b|` in `R^(2N)`, leaving out the disks flagged in `skip`.
pub fn distance(a: &[f64], b: &[f64], skip: &[bool]) -> f64 {
    a.chunks(2)
        .zip(b.chunks(2))
        .zip(skip)
        .filter(|(_, s)| !**s)
        .map(|((p, q), _)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Surface area of the unit sphere in `R^k`: `A_k = 2 pi^(k/2) / Gamma(k/2)`.
pub fn sphere_area(k: usize) -> f64 {
    2.0 * std::f64::consts::PI.powf(k as f64 / 2.0) / libm::tgamma(k as f64 / 2.0)
}

/// Volume of the ball of radius `l` in `R^dims`: `A_dims l^dims / dims`.
pub fn ball_volume(dims: usize, l: f64) -> f64 {
    sphere_area(dims) * l.powi(dims as i32) / dims as f64
}

/// `ln` of the volume between the spheres of radii `lo < hi` in `R^dims`,
/// finite where [`ball_volume`] underflows.
pub fn ln_shell_volume(dims: usize, lo: f64, hi: f64) -> f64 {
    let d = dims as f64;
    let ln_area =
        std::f64::consts::LN_2 + 0.5 * d * std::f64::consts::PI.ln() - libm::lgamma(0.5 * d);
    ln_area + d * hi.ln() - d.ln() + (-(lo / hi).powi(dims as i32)).ln_1p()
}

/// Volume of the ball of radius `l` in `R^(2N)`: `pi^N l^(2N) / Gamma(N + 1)`.
pub fn core_volume(n: usize, l: f64) -> f64 {
    (n as f64 * std::f64::consts::PI.ln() + 2.0 * n as f64 * l.ln() - libm::lgamma(n as f64 + 1.0))
        .exp()
}
