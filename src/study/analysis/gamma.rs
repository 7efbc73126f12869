//! The Gamma fit of a basin profile (docs/model.md): from moments, with
//! their errors, or from samples.

use serde::{Deserialize, Serialize};

/// Moments of a normalised profile and its Gamma fit (docs/model.md):
/// `theta = (<l^2> - <l>^2) / <l>`, `k = <l> / theta`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GammaFit {
    pub mean: f64,
    pub k: f64,
    pub theta: f64,
    /// Standard errors of `ln k` and `ln theta` from the runs' sampling
    /// ([`GammaFit::with_errors`]); `None` in reports made before they were
    /// kept, or with too few runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_errors: Option<[f64; 2]>,
}

impl GammaFit {
    /// From the weight, first and second moments `(sum w, sum w l, sum w l^2)`.
    pub fn from_moments(m: [f64; 3]) -> Option<GammaFit> {
        if m[0].is_nan() || m[0] <= 0.0 {
            return None;
        }
        let mean = m[1] / m[0];
        let var = (m[2] / m[0] - mean * mean).max(0.0);
        if mean.is_nan() || mean <= 0.0 || var.is_nan() || var <= 0.0 {
            return None;
        }
        let theta = var / mean;
        Some(GammaFit {
            mean,
            k: mean / theta,
            theta,
            log_errors: None,
        })
    }

    /// The fit of [`GammaFit::from_moments`] with the sampling errors of
    /// `ln k` and `ln theta`. `error_sums` are `sum w^2 l^j`, `j = 0..4`,
    /// over the same runs and weights: the runs are independent draws, and
    /// the mean and variance are ratio estimators whose linearised errors are
    /// `sum w^2 g(l)^2 / (sum w)^2` (`g` the influence of one run: `l - <l>`
    /// for the mean, `(l - <l>)^2 - var` for the variance). The weights
    /// (`P_n` in `S(l)`) count as fixed. Needs at least 3 runs' worth of
    /// weight (`(sum w)^2 / sum w^2 >= 3`).
    pub fn with_errors(moments: [f64; 3], error_sums: [f64; 5]) -> Option<GammaFit> {
        let mut fit = Self::from_moments(moments)?;
        let w = moments[0];
        let effective_runs = w * w / error_sums[0];
        if effective_runs.is_nan() || effective_runs < 3.0 {
            return Some(fit);
        }
        let (m, v) = (fit.mean, fit.theta * fit.mean);
        // Central sums a_j = sum w^2 (l - m)^j from the raw ones.
        let binomial = |j: usize, i: usize| -> f64 {
            (0..i).fold(1.0, |c, t| c * (j - t) as f64 / (t + 1) as f64)
        };
        let central: Vec<f64> = (0..5)
            .map(|j| {
                (0..=j)
                    .map(|i| binomial(j, i) * error_sums[i] * (-m).powi((j - i) as i32))
                    .sum()
            })
            .collect();
        let var_m = central[2] / (w * w);
        let var_v = (central[4] - 2.0 * v * central[2] + v * v * central[0]) / (w * w);
        let cov = (central[3] - v * central[1]) / (w * w);
        let var_ln_k = 4.0 * var_m / (m * m) + var_v / (v * v) - 4.0 * cov / (m * v);
        let var_ln_theta = var_v / (v * v) + var_m / (m * m) - 2.0 * cov / (m * v);
        if var_ln_k.is_finite() && var_ln_theta.is_finite() {
            fit.log_errors = Some([var_ln_k.max(0.0).sqrt(), var_ln_theta.max(0.0).sqrt()]);
        }
        Some(fit)
    }

    /// The fit of equally weighted samples, with its errors.
    pub fn from_samples(l: &[f64]) -> Option<GammaFit> {
        Self::with_errors(power_sums(l, 1.0), error_sums(l, 1.0))
    }

    /// The Gamma density at `l`.
    pub fn density(&self, l: f64) -> f64 {
        if l <= 0.0 {
            return 0.0;
        }
        ((self.k - 1.0) * (l / self.theta).ln()
            - l / self.theta
            - self.theta.ln()
            - libm::lgamma(self.k))
        .exp()
    }
}

/// `(sum w, sum w l, sum w l^2)` of samples of equal weight `w`.
pub(super) fn power_sums(l: &[f64], w: f64) -> [f64; 3] {
    l.iter()
        .fold([0.0; 3], |m, &x| [m[0] + w, m[1] + w * x, m[2] + w * x * x])
}

/// `sum w^2 l^j`, `j = 0..4`, of samples of equal weight `w`.
pub(super) fn error_sums(l: &[f64], w: f64) -> [f64; 5] {
    let mut sums = [0.0; 5];
    for &x in l {
        let mut power = w * w;
        for sum in &mut sums {
            *sum += power;
            power *= x;
        }
    }
    sums
}
