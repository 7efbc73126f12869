//! Intervals for counts and fits: Wilson's binomial interval, Student's t.

/// 95% Wilson score interval of a binomial proportion `k / m`.
pub fn wilson_interval(k: usize, m: usize) -> [f64; 2] {
    if m == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054;
    let (k, m) = (k as f64, m as f64);
    let p = k / m;
    let denom = 1.0 + z * z / m;
    let centre = (p + z * z / (2.0 * m)) / denom;
    let half = z * ((p * (1.0 - p) + z * z / (4.0 * m)) / m).sqrt() / denom;
    let lo = if k == 0.0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let hi = if k == m {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    [lo, hi]
}

/// The 97.5% quantile of Student's t with `dof` degrees of freedom: the
/// table to 30, then the Cornish-Fisher expansion about the normal's 1.96.
pub fn student_t_975(dof: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=30 => TABLE[dof - 1],
        _ => {
            let (z, nu) = (1.959_964_f64, dof as f64);
            z + (z.powi(3) + z) / (4.0 * nu)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * nu * nu)
        }
    }
}
