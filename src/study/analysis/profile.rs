//! Method 2: the weighted basin profile `S_n(l)` on logarithmic bins, the
//! unweighted `f_n(l)` derived from it, their moments and Gamma fits.

use serde::{Deserialize, Serialize};

use super::gamma::{GammaFit, error_sums, power_sums};
use super::volumes::{ball_volume, ln_shell_volume};

/// How profiles are binned and measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProfileOptions {
    /// Logarithmic bins between `l_min` and `sqrt(2N)`.
    pub bins: usize,
    pub l_min: f64,
    /// Measure `l` over the backbone only: rattlers end anywhere in their cages
    /// and blur small `l` (the paper's appendix).
    pub exclude_rattlers: bool,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        ProfileOptions {
            bins: 40,
            l_min: 0.01,
            exclude_rattlers: false,
        }
    }
}

/// A basin profile on logarithmic bins of `l`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Bin edges (`bins + 1`).
    pub edges: Vec<f64>,
    /// Runs per bin.
    pub counts: Vec<f64>,
    /// `S_n(l)`: a density with `int S_n dl = P_n`.
    #[serde(deserialize_with = "crate::study::records::nullable_reals")]
    pub s: Vec<f64>,
    /// `f_n(l)` of each bin: its runs over the starts its shell can hold,
    /// `samples P_pol_n N_s! N_l! (V(l_hi) - V(l_lo))` with `V` the ball
    /// volume. The paper's `S_n / (A_2N l^(2N-1) ...)` at the bin centre
    /// instead is biased high by the curvature of `l^(2N-1)` across a bin:
    /// by 5% at N = 4 and 13% at N = 6 on the default 40 bins. (A bin
    /// where the shell holds less than one start, `f = 1` expecting
    /// `< 1` run, shows `f > 1` whenever it holds one; its error bar,
    /// `sqrt(runs)`, then reaches down to 0.)
    #[serde(deserialize_with = "crate::study::records::nullable_reals")]
    pub f: Vec<f64>,
    /// Poisson error of `f` per bin.
    #[serde(deserialize_with = "crate::study::records::nullable_reals")]
    pub f_err: Vec<f64>,
    /// `(sum w, sum w l, sum w l^2)` of the runs (weights 1, or `P_n` in `S(l)`).
    pub moments: [f64; 3],
    /// `sum w^2 l^j`, `j = 0..4`: the sampling errors of the Gamma fit
    /// (zero in reports made before they were kept).
    #[serde(default)]
    pub error_sums: [f64; 5],
    pub gamma: Option<GammaFit>,
}

fn log_edges(bins: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..=bins)
        .map(|k| lo * (hi / lo).powf(k as f64 / bins as f64))
        .collect()
}

impl Profile {
    /// Centre (geometric) of bin `k`.
    pub fn centre(&self, k: usize) -> f64 {
        (self.edges[k] * self.edges[k + 1]).sqrt()
    }

    /// Method 2: the distances of the runs that reached one packing, out of
    /// `samples` uniform starts; `microstates` is `P_pol_n N_s! N_l!`; `dims`
    /// the dimension the distances live in (`2N`, or `2 N_b` when rattlers are
    /// left out: their uniform starts then integrate out with volume 1).
    pub fn method2(
        distances: &[f64],
        samples: usize,
        n: usize,
        dims: usize,
        microstates: f64,
        options: &ProfileOptions,
    ) -> Profile {
        let bins = options.bins.max(1);
        let edges = log_edges(bins, options.l_min, (2.0 * n as f64).sqrt());
        let mut counts = vec![0.0; bins];
        let ratio = (edges[bins] / edges[0]).ln();
        for &l in distances {
            if l < edges[0] {
                counts[0] += 1.0; // below l_min: the first bin holds it
                continue;
            }
            let k = ((l / edges[0]).ln() / ratio * bins as f64).floor() as usize;
            counts[k.min(bins - 1)] += 1.0;
        }
        let mut s = Vec::with_capacity(bins);
        let mut f = Vec::with_capacity(bins);
        let mut f_err = Vec::with_capacity(bins);
        for k in 0..bins {
            let width = edges[k + 1] - edges[k];
            s.push(counts[k] / (samples as f64 * width));
            // Starts expected in the bin if every one returned (f = 1).
            let shell = ball_volume(dims, edges[k + 1]) - ball_volume(dims, edges[k]);
            let capacity = samples as f64 * microstates * shell;
            if capacity.is_normal() {
                f.push(counts[k] / capacity);
                f_err.push(counts[k].sqrt() / capacity);
            } else {
                // At N = 100, l^(2N) underflows at small l (and the
                // microstates' count can overflow): the same ratio in logs,
                // and an empty bin is f = 0 rather than 0 / 0.
                let ln_capacity = (samples as f64).ln()
                    + microstates.ln()
                    + ln_shell_volume(dims, edges[k], edges[k + 1]);
                let ratio = |runs: f64| {
                    if counts[k] == 0.0 {
                        0.0
                    } else {
                        (runs.ln() - ln_capacity).exp().min(f64::MAX)
                    }
                };
                f.push(ratio(counts[k]));
                f_err.push(ratio(counts[k].sqrt()));
            }
        }
        let moments = power_sums(distances, 1.0);
        let error_sums = error_sums(distances, 1.0);
        Profile {
            edges,
            counts,
            s,
            f,
            f_err,
            moments,
            error_sums,
            gamma: GammaFit::with_errors(moments, error_sums),
        }
    }

    /// `S(l) = sum_n P_n S_n(l)` over `(P_n, profile)` pairs on the same bins.
    pub fn average<'a>(
        parts: impl Iterator<Item = (f64, &'a Profile)>,
        n: usize,
        options: &ProfileOptions,
    ) -> Profile {
        let bins = options.bins.max(1);
        let edges = log_edges(bins, options.l_min, (2.0 * n as f64).sqrt());
        let mut out = Profile {
            edges,
            counts: vec![0.0; bins],
            s: vec![0.0; bins],
            // f_n(l) is per packing; the average has none.
            f: Vec::new(),
            f_err: Vec::new(),
            moments: [0.0; 3],
            error_sums: [0.0; 5],
            gamma: None,
        };
        for (p, prof) in parts {
            for k in 0..bins.min(prof.s.len()) {
                out.s[k] += p * prof.s[k];
                out.counts[k] += prof.counts[k];
            }
            for j in 0..3 {
                out.moments[j] += p * prof.moments[j];
            }
            // Every run of packing n weighs P_n.
            for j in 0..5 {
                out.error_sums[j] += p * p * prof.error_sums[j];
            }
        }
        out.gamma = GammaFit::with_errors(out.moments, out.error_sums);
        out
    }
}
