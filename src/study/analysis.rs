//! Basin profiles and volumes (docs/model.md, "Basin profiles and volumes"):
//! Method 2's weighted profile `S_n(l)` and the unweighted `f_n(l)` derived from
//! it, Method 1's shells around a packing, core sizes and volumes, Gamma fits,
//! and binomial confidence intervals.

use std::collections::BTreeSet;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::Protocol;
use crate::model::classify::classify_runs;
use crate::model::classify::{Catalogue, Microstate, Outcome, analyze};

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

/// A power law `y = prefactor x^exponent` fitted by weighted least squares
/// to `ln y` against `ln x`, each point weighted by its `1 / sigma(ln y)^2`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PowerLaw {
    pub exponent: f64,
    /// 95% interval of the exponent: Student's t with `points - 2` degrees
    /// of freedom, on a standard error scaled up by `sqrt(reduced_chi2)`
    /// when the points scatter more than their errors say.
    pub exponent_interval: [f64; 2],
    pub prefactor: f64,
    /// `chi^2 / (points - 2)` with the points' own errors.
    pub reduced_chi2: f64,
    pub points: usize,
}

impl PowerLaw {
    /// The fit through `(x, y, sigma of ln y)`; `None` with fewer than three
    /// usable points (positive, finite, `sigma > 0`) or all at one `x`.
    pub fn fit(points: &[(f64, f64, f64)]) -> Option<PowerLaw> {
        let usable: Vec<(f64, f64, f64)> = points
            .iter()
            .filter(|(x, y, e)| *x > 0.0 && *y > 0.0 && e.is_finite() && *e > 0.0 && y.is_finite())
            .map(|&(x, y, e)| (x.ln(), y.ln(), 1.0 / (e * e)))
            .collect();
        if usable.len() < 3 {
            return None;
        }
        let sum = |f: &dyn Fn(&(f64, f64, f64)) -> f64| usable.iter().map(f).sum::<f64>();
        let s = sum(&|p| p.2);
        let sx = sum(&|p| p.2 * p.0);
        let sy = sum(&|p| p.2 * p.1);
        let sxx = sum(&|p| p.2 * p.0 * p.0);
        let sxy = sum(&|p| p.2 * p.0 * p.1);
        let det = s * sxx - sx * sx;
        if det.is_nan() || det <= 0.0 {
            return None;
        }
        let exponent = (s * sxy - sx * sy) / det;
        let intercept = (sxx * sy - sx * sxy) / det;
        let dof = usable.len() - 2;
        let chi2 = sum(&|p| p.2 * (p.1 - intercept - exponent * p.0).powi(2));
        let reduced_chi2 = chi2 / dof as f64;
        let error = (s / det * reduced_chi2.max(1.0)).sqrt();
        let half = student_t_975(dof) * error;
        Some(PowerLaw {
            exponent,
            exponent_interval: [exponent - half, exponent + half],
            prefactor: intercept.exp(),
            reduced_chi2,
            points: usable.len(),
        })
    }

    pub fn at(&self, x: f64) -> f64 {
        self.prefactor * x.powf(self.exponent)
    }

    /// Whether the 95% interval holds `exponent`.
    pub fn admits(&self, exponent: f64) -> bool {
        (self.exponent_interval[0]..=self.exponent_interval[1]).contains(&exponent)
    }
}

impl std::fmt::Display for PowerLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "exponent {:.3} (95% interval {:.3} to {:.3}; {} points, chi2/dof {:.2})",
            self.exponent,
            self.exponent_interval[0],
            self.exponent_interval[1],
            self.points,
            self.reduced_chi2
        )
    }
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

/// `(sum w, sum w l, sum w l^2)` of samples of equal weight `w`.
fn power_sums(l: &[f64], w: f64) -> [f64; 3] {
    l.iter()
        .fold([0.0; 3], |m, &x| [m[0] + w, m[1] + w * x, m[2] + w * x * x])
}

/// `sum w^2 l^j`, `j = 0..4`, of samples of equal weight `w`.
fn error_sums(l: &[f64], w: f64) -> [f64; 5] {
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

/// A basin profile on logarithmic bins of `l`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Bin edges (`bins + 1`).
    pub edges: Vec<f64>,
    /// Runs per bin.
    pub counts: Vec<f64>,
    /// `S_n(l)`: a density with `int S_n dl = P_n`.
    #[serde(deserialize_with = "super::records::nullable_reals")]
    pub s: Vec<f64>,
    /// `f_n(l)` of each bin: its runs over the starts its shell can hold,
    /// `samples P_pol_n N_s! N_l! (V(l_hi) - V(l_lo))` with `V` the ball
    /// volume. The paper's `S_n / (A_2N l^(2N-1) ...)` at the bin centre
    /// instead is biased high by the curvature of `l^(2N-1)` across a bin:
    /// by 5% at N = 4 and 13% at N = 6 on the default 40 bins. (A bin
    /// where the shell holds less than one start, `f = 1` expecting
    /// `< 1` run, shows `f > 1` whenever it holds one; its error bar,
    /// `sqrt(runs)`, then reaches down to 0.)
    #[serde(deserialize_with = "super::records::nullable_reals")]
    pub f: Vec<f64>,
    /// Poisson error of `f` per bin.
    #[serde(deserialize_with = "super::records::nullable_reals")]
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

/// One shell of Method 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shell {
    pub l: f64,
    /// Points drawn on the shell.
    pub points: usize,
    /// Points inside the box (the rest count as not returning, unsimulated).
    pub inside: usize,
    /// Points that reached the packing's microstate.
    pub returned: usize,
    /// `f_n(l) = returned / points`.
    pub f: f64,
    /// Binomial standard error of `f`.
    pub f_err: f64,
}

/// Method 1 around one microstate of a packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Method1 {
    pub packing: usize,
    pub microstate: Microstate,
    pub n: usize,
    pub protocol: Protocol,
    pub seed: u64,
    pub backend: String,
    pub shells: Vec<Shell>,
    /// Core size: the largest sampled `l` below which every shell returned fully.
    pub l_c: Option<f64>,
    /// Core volume `pi^N l_c^(2N) / Gamma(N + 1)`.
    pub v_c: Option<f64>,
}

/// Method 1 results of several runs (`basins profile --json`, each over a
/// group of one catalogue's packings, so that a long run is kept group by
/// group), joined for one figure: each packing once, and every run at one
/// setting (N, protocol, points a shell), since a fit across settings would
/// mix biases. `parts` are (where it came from, its results).
pub fn join_method1(parts: Vec<(String, Vec<Method1>)>) -> Result<Vec<Method1>, BasinsError> {
    let setting = |m: &Method1| (m.n, m.protocol, m.shells.first().map(|s| s.points));
    let mut joined: Vec<Method1> = Vec::new();
    for (source, part) in parts {
        for m in part {
            if let Some(first) = joined.first()
                && setting(first) != setting(&m)
            {
                return Err(BasinsError::invalid(format!(
                    "{source}: packing {} ran at another N, protocol or point count than packing {}; join runs of one setting",
                    m.packing, first.packing
                )));
            }
            if joined.iter().any(|o| o.packing == m.packing) {
                return Err(BasinsError::invalid(format!(
                    "packing {} is in more than one Method 1 file ({source})",
                    m.packing
                )));
            }
            joined.push(m);
        }
    }
    Ok(joined)
}

/// A point uniform on the sphere of radius `l` about `centre` (Gaussian
/// direction, normalised); stream `(seed, shell, index)`.
pub fn shell_point(centre: &[f64], l: f64, seed: u64, shell: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ shell.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream(index);
    let g: Vec<f64> = (0..centre.len())
        .map(|_| {
            // Box-Muller: two uniforms per normal keeps the stream simple.
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        })
        .collect();
    let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    centre
        .iter()
        .zip(&g)
        .map(|(c, x)| c + l * x / norm)
        .collect()
}

/// The reference state of `packing` and the microstate it classifies as:
/// what Method 1's runs must return to.
pub(crate) fn method1_target(
    catalogue: &mut Catalogue,
    packing: usize,
) -> Result<(Vec<f64>, Microstate), BasinsError> {
    let system = catalogue.system();
    let entry = catalogue.packings.get(packing).ok_or_else(|| {
        BasinsError::invalid(format!(
            "the catalogue has no packing {packing} ({} packings)",
            catalogue.packings.len()
        ))
    })?;
    let (reference, phi) = (entry.reference.clone(), entry.phi_j);
    match catalogue.classify(&system, &reference, &analyze(&system, &reference, phi), phi) {
        Outcome::Stable { microstate, .. } => Ok((reference, microstate)),
        other => Err(BasinsError::invalid(format!(
            "packing {packing}'s reference state classifies as {other:?}"
        ))),
    }
}

fn check_radii(radii: &[f64]) -> Result<(), BasinsError> {
    match radii.iter().find(|l| !l.is_finite() || **l <= 0.0) {
        Some(bad) => Err(BasinsError::invalid(format!(
            "radius {bad} is not a positive finite number"
        ))),
        None => Ok(()),
    }
}

/// The `points` starts of shell number `shell` (radius `l`) that lie in the
/// box, flattened; the rest count as not returning and are never run.
pub(crate) fn shell_starts(
    reference: &[f64],
    l: f64,
    seed: u64,
    shell: usize,
    points: usize,
) -> Vec<f64> {
    (0..points as u64)
        .map(|i| shell_point(reference, l, seed, shell as u64, i))
        .filter(|p| p.iter().all(|c| (0.0..=1.0).contains(c)))
        .flatten()
        .collect()
}

fn shell_of(l: f64, points: usize, inside: usize, returned: usize) -> Shell {
    let f = returned as f64 / points.max(1) as f64;
    Shell {
        l,
        points,
        inside,
        returned,
        f,
        f_err: (f * (1.0 - f) / points.max(1) as f64).sqrt(),
    }
}

/// Runs of `runs` that reached `target`; `None` when the engine was interrupted.
fn returned_to(
    catalogue: &mut Catalogue,
    runs: &[Option<crate::model::RunResult>],
    target: Microstate,
) -> Option<usize> {
    if runs.iter().any(Option::is_none) {
        return None;
    }
    Some(
        classify_runs(catalogue, runs)
            .iter()
            .filter(
                |(o, _)| matches!(o, Outcome::Stable { microstate, .. } if *microstate == target),
            )
            .count(),
    )
}

#[allow(clippy::too_many_arguments)]
fn method1_result(
    packing: usize,
    target: Microstate,
    n: usize,
    protocol: &Protocol,
    seed: u64,
    engine: &dyn Engine,
    shells: Vec<Shell>,
) -> Method1 {
    let mut sorted: Vec<&Shell> = shells.iter().collect();
    sorted.sort_by(|a, b| a.l.total_cmp(&b.l));
    let l_c = sorted
        .iter()
        .take_while(|s| s.returned == s.points && s.points > 0)
        .last()
        .map(|s| s.l);
    Method1 {
        packing,
        microstate: target,
        n,
        protocol: *protocol,
        seed,
        backend: engine.describe(),
        shells,
        l_c,
        v_c: l_c.map(|l| core_volume(n, l)),
    }
}

/// Method 1: `points` starts on each shell of `radii` around the reference
/// state of `packing`; the fraction that returns to its microstate. Shell
/// `s` draws its points from stream `(seed, s)`, `s` its place in `radii`.
#[allow(clippy::too_many_arguments)]
pub fn method1(
    catalogue: &mut Catalogue,
    packing: usize,
    radii: &[f64],
    points: usize,
    seed: u64,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
) -> Result<Method1, BasinsError> {
    protocol.validate()?;
    let system = catalogue.system();
    let (reference, target) = method1_target(catalogue, packing)?;
    check_radii(radii)?;
    let mut shells = Vec::new();
    for (s, &l) in radii.iter().enumerate() {
        let initial = shell_starts(&reference, l, seed, s, points);
        let batch = Batch {
            system: &system,
            protocol,
            initial: &initial,
        };
        let runs = engine.run(&batch, control)?;
        let returned = returned_to(catalogue, &runs, target).ok_or(BasinsError::Interrupted)?;
        shells.push(shell_of(l, points, runs.len(), returned));
    }
    Ok(method1_result(
        packing,
        target,
        system.n(),
        protocol,
        seed,
        engine,
        shells,
    ))
}

/// Method 1 up to the core only, for Fig. 4: the shells of `radii` in
/// increasing order, each packing stopping at its first shell that does not
/// fully return (larger shells cannot change `l_c`). One engine batch per
/// radius holds every packing still in its core, so the batches stay wide
/// however few points a shell has. Shell `s` of the sorted radii draws from
/// stream `(seed, s)`, as [`method1`] does with the same radii in that order,
/// so each result is a prefix of [`method1`]'s.
#[allow(clippy::too_many_arguments)]
pub fn method1_cores(
    catalogue: &mut Catalogue,
    packings: &[usize],
    radii: &[f64],
    points: usize,
    seed: u64,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
) -> Result<Vec<Method1>, BasinsError> {
    protocol.validate()?;
    check_radii(radii)?;
    let system = catalogue.system();
    let mut sorted = radii.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut targets = Vec::with_capacity(packings.len());
    for &p in packings {
        targets.push(method1_target(catalogue, p)?);
    }
    let mut shells: Vec<Vec<Shell>> = vec![Vec::new(); packings.len()];
    let mut in_core = vec![true; packings.len()];
    for (s, &l) in sorted.iter().enumerate() {
        let active: Vec<usize> = (0..packings.len()).filter(|&k| in_core[k]).collect();
        if active.is_empty() {
            break;
        }
        let starts: Vec<Vec<f64>> = active
            .iter()
            .map(|&k| shell_starts(&targets[k].0, l, seed, s, points))
            .collect();
        let initial: Vec<f64> = starts.iter().flatten().copied().collect();
        let batch = Batch {
            system: &system,
            protocol,
            initial: &initial,
        };
        let runs = engine.run(&batch, control)?;
        let mut offset = 0;
        for (&k, own) in active.iter().zip(&starts) {
            let count = own.len() / (2 * system.n());
            let mine = &runs[offset..offset + count];
            offset += count;
            let returned =
                returned_to(catalogue, mine, targets[k].1).ok_or(BasinsError::Interrupted)?;
            in_core[k] = returned == points && points > 0;
            shells[k].push(shell_of(l, points, count, returned));
        }
    }
    Ok(packings
        .iter()
        .zip(targets)
        .zip(shells)
        .map(|((&p, (_, target)), shells)| {
            method1_result(p, target, system.n(), protocol, seed, engine, shells)
        })
        .collect())
}

/// Distinct values, for reports.
pub fn distinct(values: impl Iterator<Item = usize>) -> usize {
    values.collect::<BTreeSet<_>>().len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn method1_of(packing: usize, points: usize) -> Method1 {
        Method1 {
            packing,
            microstate: Microstate {
                packing,
                polarization: 0,
                permutation: 0,
            },
            n: 6,
            protocol: Protocol::reference(),
            seed: 1,
            backend: "cpu".into(),
            shells: vec![Shell {
                l: 0.01,
                points,
                inside: points,
                returned: points,
                f: 1.0,
                f_err: 0.0,
            }],
            l_c: Some(0.01),
            v_c: Some(1e-20),
        }
    }

    /// Groups of packings join into one set; a packing in two groups, or
    /// groups run at different point counts, are refused by name.
    #[test]
    fn method1_groups_join_once_each_at_one_setting() {
        let a = vec![method1_of(0, 400), method1_of(1, 400)];
        let b = vec![method1_of(2, 400)];
        let joined = join_method1(vec![("a".into(), a.clone()), ("b".into(), b)]).unwrap();
        assert_eq!(
            joined.iter().map(|m| m.packing).collect::<Vec<_>>(),
            [0, 1, 2]
        );
        let twice = join_method1(vec![
            ("a".into(), a.clone()),
            ("c".into(), vec![method1_of(1, 400)]),
        ])
        .unwrap_err()
        .to_string();
        assert!(
            twice.contains("packing 1") && twice.contains("(c)"),
            "{twice}"
        );
        let mixed = join_method1(vec![("a".into(), a), ("d".into(), vec![method1_of(3, 40)])])
            .unwrap_err()
            .to_string();
        assert!(
            mixed.contains("d: packing 3") && mixed.contains("point count"),
            "{mixed}"
        );
    }

    /// Method 2 on synthetic runs where every start returns: uniform starts
    /// in the unit cube of `R^dims`, each run's `l` its distance to the
    /// centre, so `f(l) = 1` exactly while the shell stays inside the cube
    /// (`l < 1/2`) and `f < 1` beyond. Every bin's `f` is within 4 of its
    /// errors of that, and none is above 1 beyond its interval.
    #[test]
    fn f_of_l_is_one_where_every_start_returns_and_never_above_one() {
        for (n, samples) in [(2usize, 400_000usize), (4, 400_000), (6, 12_000_000)] {
            let dims = 2 * n;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7 + n as u64);
            let distances: Vec<f64> = (0..samples)
                .map(|_| {
                    (0..dims)
                        .map(|_| (rng.random::<f64>() - 0.5).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .collect();
            let options = ProfileOptions::default();
            let profile = Profile::method2(&distances, samples, n, dims, 1.0, &options);
            let mut checked = 0;
            for k in 0..options.bins {
                let (f, err) = (profile.f[k], profile.f_err[k]);
                assert!(f - 3.0 * err <= 1.0, "N = {n}, bin {k}: f = {f} +- {err}");
                if profile.edges[k + 1] < 0.5 && profile.counts[k] >= 50.0 {
                    assert!(
                        (f - 1.0).abs() < 4.0 * err,
                        "N = {n}, bin {k}: f = {f} +- {err}"
                    );
                    checked += 1;
                }
            }
            assert!(checked >= 2, "N = {n}: {checked} bins inside the cube");
            // S integrates to the share of runs that reached the packing: all.
            let integral: f64 = (0..options.bins)
                .map(|k| profile.s[k] * (profile.edges[k + 1] - profile.edges[k]))
                .sum();
            assert!((integral - 1.0).abs() < 1e-9, "N = {n}: int S = {integral}");
        }
    }

    /// `S(l) = sum_n P_n S_n(l)`, the paper's Eq. (average), and its Gamma
    /// fit is normalised: its moments are those of `S` divided by its own
    /// integral (`sum_n P_n^2` here), so the fit is a density.
    #[test]
    fn the_average_profile_is_the_papers_sum_and_its_fit_a_density() {
        let options = ProfileOptions::default();
        let samples = 1000;
        // Packing a: 600 runs at l = 0.5; packing b: 400 runs at l = 1.0.
        let a = Profile::method2(&vec![0.5; 600], samples, 3, 6, 1.0, &options);
        let b = Profile::method2(&vec![1.0; 400], samples, 3, 6, 1.0, &options);
        let (pa, pb) = (0.6, 0.4);
        let avg = Profile::average([(pa, &a), (pb, &b)].into_iter(), 3, &options);
        for k in 0..options.bins {
            assert!((avg.s[k] - (pa * a.s[k] + pb * b.s[k])).abs() < 1e-12);
        }
        let fit = avg.gamma.expect("fit");
        // Weights P_n S_n: 0.6 * 0.6 at 0.5 and 0.4 * 0.4 at 1.0.
        let (wa, wb) = (pa * pa, pb * pb);
        let mean = (wa * 0.5 + wb * 1.0) / (wa + wb);
        assert!((fit.mean - mean).abs() < 1e-12, "{} vs {mean}", fit.mean);
        let area: f64 = (1..4000).map(|k| fit.density(k as f64 * 1e-3) * 1e-3).sum();
        assert!((area - 1.0).abs() < 1e-3, "int Gamma = {area}");
    }

    /// Gamma draws with integer shape `k`: sums of `k` exponentials.
    fn gamma_draws(k: usize, theta: f64, n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
        (0..n)
            .map(|_| {
                -theta
                    * (0..k)
                        .map(|_| (1.0 - rng.random::<f64>()).ln())
                        .sum::<f64>()
            })
            .collect()
    }

    /// The standard deviation of `values`.
    fn spread(values: &[f64]) -> f64 {
        let m = values.iter().sum::<f64>() / values.len() as f64;
        (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
    }

    /// The errors of `ln k` and `ln theta` are the spread of the fit over
    /// replicate samples: 60 equally weighted runs (the size of an N = 100
    /// census), and an `S(l)` of two packings with weights `P_n` through
    /// `Profile::average`, the path every census takes.
    #[test]
    fn gamma_fit_errors_match_the_spread_over_replicates() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let options = ProfileOptions::default();
        let replicates = 1500;
        let (mut single, mut averaged) = (Vec::new(), Vec::new());
        let (mut single_err, mut averaged_err) = ([0.0; 2], [0.0; 2]);
        for _ in 0..replicates {
            let l = gamma_draws(20, 0.02, 60, &mut rng);
            let fit = GammaFit::from_samples(&l).unwrap();
            let e = fit.log_errors.expect("errors with 60 runs");
            single.push((fit.k.ln(), fit.theta.ln()));
            single_err = [single_err[0] + e[0], single_err[1] + e[1]];
            let mut packing = |k, theta, runs| {
                Profile::method2(
                    &gamma_draws(k, theta, runs, &mut rng),
                    70,
                    6,
                    12,
                    1.0,
                    &options,
                )
            };
            let (a, b) = (packing(16, 0.03, 40), packing(30, 0.025, 30));
            let avg = Profile::average([(0.6, &a), (0.4, &b)].into_iter(), 6, &options);
            let fit = avg.gamma.unwrap();
            let e = fit.log_errors.expect("errors of the average");
            averaged.push((fit.k.ln(), fit.theta.ln()));
            averaged_err = [averaged_err[0] + e[0], averaged_err[1] + e[1]];
        }
        for (what, fits, err) in [
            ("single", &single, single_err),
            ("averaged", &averaged, averaged_err),
        ] {
            for (j, name) in ["ln k", "ln theta"].iter().enumerate() {
                let observed = spread(
                    &fits
                        .iter()
                        .map(|f| if j == 0 { f.0 } else { f.1 })
                        .collect::<Vec<_>>(),
                );
                let predicted = err[j] / replicates as f64;
                assert!(
                    (predicted / observed - 1.0).abs() < 0.15,
                    "{what} {name}: predicted {predicted:.4}, observed {observed:.4}"
                );
            }
        }
        // Two runs' worth of weight give no error.
        assert!(
            GammaFit::from_samples(&[0.5, 0.6])
                .unwrap()
                .log_errors
                .is_none()
        );
    }

    /// A power law is recovered exactly from exact points, and on noisy
    /// points its 95% interval holds the true exponent in about 95% of
    /// replicates (seven points, as in the S(l)-over-N figure).
    #[test]
    fn power_law_fit_recovers_the_exponent_and_its_interval_covers() {
        let xs = [2.0_f64, 4.0, 6.0, 8.0, 10.0, 12.0, 100.0];
        let exact: Vec<(f64, f64, f64)> = xs.iter().map(|&x| (x, 6.5 * x.powf(0.5), 0.1)).collect();
        let law = PowerLaw::fit(&exact).unwrap();
        assert!((law.exponent - 0.5).abs() < 1e-12 && (law.prefactor - 6.5).abs() < 1e-9);
        assert!(law.reduced_chi2 < 1e-20 && law.admits(0.5) && !law.admits(1.0));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let replicates = 2000;
        let covered = (0..replicates)
            .filter(|_| {
                let points: Vec<(f64, f64, f64)> = xs
                    .iter()
                    .enumerate()
                    .map(|(i, &x)| {
                        let sigma = 0.05 + 0.02 * i as f64;
                        // A normal draw from twelve uniforms.
                        let z = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                        (x, 6.5 * x.powf(-0.25) * (sigma * z).exp(), sigma)
                    })
                    .collect();
                PowerLaw::fit(&points).unwrap().admits(-0.25)
            })
            .count();
        let coverage = covered as f64 / replicates as f64;
        assert!((0.93..=0.995).contains(&coverage), "coverage {coverage}");
        assert!(PowerLaw::fit(&exact[..2]).is_none());
        // Student's t: the table meets the expansion at 30 and falls to 1.96.
        assert!((student_t_975(30) - student_t_975(31)).abs() < 3e-3);
        assert!(
            student_t_975(5) > student_t_975(6) && (student_t_975(100_000) - 1.96).abs() < 1e-3
        );
    }

    /// At N = 100, `l^(2N)` underflows in the small-`l` bins and the
    /// microstate count is ~1e131: `f_n(l)` stays a number (0 where no run
    /// is), the log-space shell volume agrees with the direct one where
    /// both are finite, and the profile's JSON reads back.
    #[test]
    fn f_of_l_stays_finite_at_n100() {
        for (dims, lo, hi) in [(12, 0.3, 0.4), (40, 0.9, 1.1), (200, 0.95, 1.0)] {
            let direct = (ball_volume(dims, hi) - ball_volume(dims, lo)).ln();
            let logs = ln_shell_volume(dims, lo, hi);
            assert!(
                (direct - logs).abs() < 1e-9 * direct.abs().max(1.0),
                "{dims}: {direct} vs {logs}"
            );
        }
        let options = ProfileOptions::default();
        let distances: Vec<f64> = (0..40).map(|k| 0.8 + 0.01 * k as f64).collect();
        let profile = Profile::method2(&distances, 40, 100, 200, 1.6e131, &options);
        assert!(
            profile
                .f
                .iter()
                .chain(&profile.f_err)
                .all(|v| v.is_finite())
        );
        assert_eq!(profile.f[0], 0.0);
        assert!(profile.f.iter().any(|&v| v > 0.0));
        let json = serde_json::to_string(&profile).unwrap();
        let back: Profile = serde_json::from_str(&json).unwrap();
        assert_eq!(back, profile);
        // A report written before this kept NaN as null: it still reads.
        let with_null = json.replacen("\"f\":[0.0", "\"f\":[null", 1);
        let old: Profile = serde_json::from_str(&with_null).unwrap();
        assert!(old.f[0].is_nan());
    }
}
