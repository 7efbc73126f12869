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
        })
    }

    pub fn from_samples(l: &[f64]) -> Option<GammaFit> {
        let m = l
            .iter()
            .fold([0.0; 3], |m, &x| [m[0] + 1.0, m[1] + x, m[2] + x * x]);
        Self::from_moments(m)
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

/// A basin profile on logarithmic bins of `l`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Bin edges (`bins + 1`).
    pub edges: Vec<f64>,
    /// Runs per bin.
    pub counts: Vec<f64>,
    /// `S_n(l)`: a density with `int S_n dl = P_n`.
    pub s: Vec<f64>,
    /// `f_n(l)` of each bin: its runs over the starts its shell can hold,
    /// `samples P_pol_n N_s! N_l! (V(l_hi) - V(l_lo))` with `V` the ball
    /// volume. The paper's `S_n / (A_2N l^(2N-1) ...)` at the bin centre
    /// instead is biased high by the curvature of `l^(2N-1)` across a bin:
    /// by 5% at N = 4 and 13% at N = 6 on the default 40 bins. (A bin
    /// where the shell holds less than one start, `f = 1` expecting
    /// `< 1` run, shows `f > 1` whenever it holds one; its error bar,
    /// `sqrt(runs)`, then reaches down to 0.)
    pub f: Vec<f64>,
    /// Poisson error of `f` per bin.
    pub f_err: Vec<f64>,
    /// `(sum w, sum w l, sum w l^2)` of the runs (weights 1, or `P_n` in `S(l)`).
    pub moments: [f64; 3],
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
            f.push(counts[k] / capacity);
            f_err.push(counts[k].sqrt() / capacity);
        }
        let moments = distances
            .iter()
            .fold([0.0; 3], |m, &x| [m[0] + 1.0, m[1] + x, m[2] + x * x]);
        Profile {
            edges,
            counts,
            s,
            f,
            f_err,
            moments,
            gamma: GammaFit::from_moments(moments),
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
        }
        out.gamma = GammaFit::from_moments(out.moments);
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
fn method1_target(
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
fn shell_starts(reference: &[f64], l: f64, seed: u64, shell: usize, points: usize) -> Vec<f64> {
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
}
