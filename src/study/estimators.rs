//! How many packings exist, from how often each seen one was seen: the
//! richness estimators beyond Chao1 ([`super::richness`]), and the
//! accumulation curve a census traces as it runs.
//!
//! Every estimator reads the frequency counts `f_k` (packings seen exactly
//! `k` times) of `n` MS samples with `S_obs` packings seen:
//! - **iChao1** (Chiu, Wang, Walther & Chao 2014): Chao1 plus a correction
//!   from `f3` and `f4`; still a lower bound, a tighter one.
//! - **ACE** (Chao & Lee 1992), abundance-based coverage with the rare
//!   threshold `k <= 10`: the rare packings scaled by their sample coverage
//!   `1 - f1 / N_rare`, with a coefficient-of-variation term. Undefined when
//!   every rare sample is a singleton (coverage 0).
//! - **First- and second-order jackknife** (Burnham & Overton 1978):
//!   `S_obs + f1 (n-1)/n` and `S_obs + f1 (2n-3)/n - f2 (n-2)^2 / (n (n-1))`.
//! - **Michaelis-Menten extrapolation** of the accumulation curve
//!   `S(m) = S_max m / (B + m)`, fitted by least squares to its points.
//!
//! None is unbiased at every coverage; which one to believe at the N = 12
//! census's coverage is measured on synthetic populations of known size
//! (the tests here, docs/analysis.md).

use serde::{Deserialize, Serialize};

/// The estimators [`Estimates`] holds, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    Observed,
    Chao1,
    #[serde(rename = "ichao1")]
    IChao1,
    Ace,
    Jackknife1,
    Jackknife2,
    /// The asymptote of the accumulation curve ([`MichaelisMenten`]): needs
    /// the order of the samples, not only their counts.
    MichaelisMenten,
}

impl Estimator {
    pub const ALL: [Estimator; 7] = [
        Estimator::Observed,
        Estimator::Chao1,
        Estimator::IChao1,
        Estimator::Ace,
        Estimator::Jackknife1,
        Estimator::Jackknife2,
        Estimator::MichaelisMenten,
    ];

    pub fn label(self) -> &'static str {
        match self {
            Estimator::Observed => "observed",
            Estimator::Chao1 => "Chao1",
            Estimator::IChao1 => "iChao1",
            Estimator::Ace => "ACE",
            Estimator::Jackknife1 => "jackknife 1",
            Estimator::Jackknife2 => "jackknife 2",
            Estimator::MichaelisMenten => "Michaelis-Menten",
        }
    }
}

/// The frequency counts of a sample: `f[k - 1]` packings seen `k` times.
#[derive(Clone, Debug, PartialEq)]
pub struct Frequencies {
    pub samples: usize,
    pub observed: usize,
    f: Vec<usize>,
}

impl Frequencies {
    /// From the samples of each packing (zeros ignored); `None` without one.
    pub fn of(counts: &[usize]) -> Option<Frequencies> {
        let mut f = Vec::new();
        let (mut samples, mut observed) = (0, 0);
        for &c in counts.iter().filter(|&&c| c > 0) {
            if f.len() < c {
                f.resize(c, 0);
            }
            f[c - 1] += 1;
            samples += c;
            observed += 1;
        }
        (samples > 0).then_some(Frequencies {
            samples,
            observed,
            f,
        })
    }

    /// `f_k`: packings seen exactly `k >= 1` times.
    pub fn f(&self, k: usize) -> usize {
        self.f.get(k.wrapping_sub(1)).copied().unwrap_or(0)
    }

    /// The bias-corrected Chao1 (the form of [`super::richness`]).
    pub fn chao1(&self) -> f64 {
        self.observed as f64 + super::richness::chao1_unseen(self.samples, self.f(1), self.f(2))
    }

    /// iChao1: Chao1 plus `(n-3)/(4n) f3/f4 max(f1 - (n-3)/(n-1) f2 f3 / (2 f4), 0)`,
    /// with `f4` taken as 1 when it is 0 (Chiu et al. 2014).
    pub fn ichao1(&self) -> f64 {
        let n = self.samples as f64;
        let [f1, f2, f3, f4] = [1, 2, 3, 4].map(|k| self.f(k) as f64);
        let f4 = f4.max(1.0);
        let gap = (f1 - (n - 3.0) / (n - 1.0) * f2 * f3 / (2.0 * f4)).max(0.0);
        let extra = if n > 3.0 {
            (n - 3.0) / (4.0 * n) * f3 / f4 * gap
        } else {
            0.0
        };
        self.chao1() + extra
    }

    /// ACE with rare packings those seen at most 10 times; `None` when
    /// every rare sample is a singleton.
    pub fn ace(&self) -> Option<f64> {
        const RARE: usize = 10;
        let rare = |k: usize| k <= RARE;
        let (mut s_rare, mut s_abundant, mut n_rare, mut pairs) = (0.0, 0.0, 0.0, 0.0);
        for (index, &fk) in self.f.iter().enumerate() {
            let (k, fk) = (index + 1, fk as f64);
            if rare(k) {
                s_rare += fk;
                n_rare += k as f64 * fk;
                pairs += (k * (k - 1)) as f64 * fk;
            } else {
                s_abundant += fk;
            }
        }
        if s_rare == 0.0 {
            return Some(s_abundant);
        }
        let coverage = 1.0 - self.f(1) as f64 / n_rare;
        if coverage <= 0.0 {
            return None;
        }
        let cv2 = if n_rare > 1.0 {
            (s_rare / coverage * pairs / (n_rare * (n_rare - 1.0)) - 1.0).max(0.0)
        } else {
            0.0
        };
        Some(s_abundant + s_rare / coverage + self.f(1) as f64 / coverage * cv2)
    }

    pub fn jackknife1(&self) -> f64 {
        let n = self.samples as f64;
        self.observed as f64 + self.f(1) as f64 * (n - 1.0) / n
    }

    pub fn jackknife2(&self) -> f64 {
        let n = self.samples as f64;
        let (f1, f2) = (self.f(1) as f64, self.f(2) as f64);
        if n < 2.0 {
            return self.jackknife1();
        }
        self.observed as f64 + f1 * (2.0 * n - 3.0) / n - f2 * (n - 2.0).powi(2) / (n * (n - 1.0))
    }

    /// One estimator's value (`None` where it is undefined, and for
    /// [`Estimator::MichaelisMenten`], which needs the samples' order).
    pub fn estimate(&self, estimator: Estimator) -> Option<f64> {
        match estimator {
            Estimator::Observed => Some(self.observed as f64),
            Estimator::Chao1 => Some(self.chao1()),
            Estimator::IChao1 => Some(self.ichao1()),
            Estimator::Ace => self.ace(),
            Estimator::Jackknife1 => Some(self.jackknife1()),
            Estimator::Jackknife2 => Some(self.jackknife2()),
            Estimator::MichaelisMenten => None,
        }
    }
}

/// MS samples between points of an accumulation curve: twenty points or
/// more, every 1,000 samples from 20,000.
pub fn accumulation_step(samples: usize) -> usize {
    (samples / 20).clamp(1, 1_000)
}

/// Distinct packings against samples, as a census adds them: `(m, S(m))`
/// after every `every` samples of `labels` (in the order they ran) and at
/// the end.
pub fn accumulation(labels: &[usize], every: usize) -> Vec<(usize, usize)> {
    let every = every.max(1);
    let mut seen = std::collections::HashSet::new();
    let mut curve = Vec::new();
    for (k, &label) in labels.iter().enumerate() {
        seen.insert(label);
        if (k + 1) % every == 0 || k + 1 == labels.len() {
            curve.push((k + 1, seen.len()));
        }
    }
    curve
}

/// `S(m) = s_max m / (half + m)` fitted to an accumulation curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MichaelisMenten {
    /// The asymptote: the packings the curve approaches.
    pub s_max: f64,
    /// Samples at which the curve reaches half of `s_max`.
    pub half: f64,
}

impl MichaelisMenten {
    /// Least squares on the points themselves (not a linearised form, which
    /// weights the first points most): for each `half` the best `s_max` is
    /// linear, so a golden-section search over `ln half` finds the minimum.
    /// `None` with fewer than three points or a curve that does not bend.
    pub fn fit(curve: &[(usize, usize)]) -> Option<MichaelisMenten> {
        if curve.len() < 3 || curve.iter().any(|&(m, _)| m == 0) {
            return None;
        }
        let best_s_max = |half: f64| {
            let (mut num, mut den) = (0.0, 0.0);
            for &(m, s) in curve {
                let g = m as f64 / (half + m as f64);
                num += g * s as f64;
                den += g * g;
            }
            num / den
        };
        let residual = |ln_half: f64| {
            let half = ln_half.exp();
            let s_max = best_s_max(half);
            curve
                .iter()
                .map(|&(m, s)| (s as f64 - s_max * m as f64 / (half + m as f64)).powi(2))
                .sum::<f64>()
        };
        let last = curve.last().unwrap().0 as f64;
        // From a hundredth of the first point to 1e4 times the last: a
        // minimum at the upper end is a straight curve, with no asymptote.
        let (mut lo, mut hi) = ((curve[0].0 as f64 * 0.01).ln(), (last * 1e4).ln());
        let ratio = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..200 {
            let a = hi - ratio * (hi - lo);
            let b = lo + ratio * (hi - lo);
            if residual(a) < residual(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let half = (0.5 * (lo + hi)).exp();
        if half > last * 1e3 {
            return None;
        }
        Some(MichaelisMenten {
            s_max: best_s_max(half),
            half,
        })
    }

    pub fn at(&self, m: f64) -> f64 {
        self.s_max * m / (self.half + m)
    }
}

/// Every estimator on one sample, with the accumulation curve's fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimates {
    pub samples: usize,
    pub observed: usize,
    pub singletons: usize,
    pub doubletons: usize,
    /// `(estimator, value)` in [`Estimator::ALL`]'s order; undefined ones
    /// left out.
    pub values: Vec<(Estimator, f64)>,
    pub michaelis_menten: Option<MichaelisMenten>,
}

impl Estimates {
    /// The estimates from the packing label of each MS sample, in the order
    /// the samples ran (the order matters only to the accumulation curve),
    /// with the curve sampled `every` samples.
    pub fn of_labels(labels: &[usize], every: usize) -> Option<Estimates> {
        let mut counts = std::collections::HashMap::<usize, usize>::new();
        for &l in labels {
            *counts.entry(l).or_default() += 1;
        }
        let counts: Vec<usize> = counts.into_values().collect();
        let mut estimates = Estimates::of_counts(&counts)?;
        estimates.michaelis_menten = MichaelisMenten::fit(&accumulation(labels, every));
        if let Some(mm) = estimates.michaelis_menten {
            estimates
                .values
                .push((Estimator::MichaelisMenten, mm.s_max));
        }
        Some(estimates)
    }

    /// The estimates from the samples of each packing (no curve).
    pub fn of_counts(counts: &[usize]) -> Option<Estimates> {
        let f = Frequencies::of(counts)?;
        Some(Estimates {
            samples: f.samples,
            observed: f.observed,
            singletons: f.f(1),
            doubletons: f.f(2),
            values: Estimator::ALL
                .into_iter()
                .filter_map(|e| f.estimate(e).map(|v| (e, v)))
                .collect(),
            michaelis_menten: None,
        })
    }

    pub fn get(&self, estimator: Estimator) -> Option<f64> {
        self.values
            .iter()
            .find(|(e, _)| *e == estimator)
            .map(|&(_, v)| v)
    }
}

/// A population of `classes` packings shaped like a measured one: the
/// measured fractions' rank-abundance curve (log fraction against rank
/// quantile) stretched to `classes` ranks and normalised, so that 594
/// measured N = 8 fractions become, say, 12,000 with the same spread of
/// decades and the same curvature. Most probable first; `None` with fewer
/// than two positive fractions or no classes.
pub fn stretched_population(fractions: &[f64], classes: usize) -> Option<Vec<f64>> {
    let mut logs: Vec<f64> = fractions
        .iter()
        .filter(|f| f.is_finite() && **f > 0.0)
        .map(|f| f.ln())
        .collect();
    if logs.len() < 2 || classes == 0 {
        return None;
    }
    logs.sort_by(|a, b| b.total_cmp(a));
    let last = (logs.len() - 1) as f64;
    let weights: Vec<f64> = (0..classes)
        .map(|j| {
            // Rank quantile in [0, 1], first class at the top, last at the bottom.
            let q = if classes == 1 {
                0.0
            } else {
                j as f64 / (classes - 1) as f64
            };
            let pos = q * last;
            let k = (pos.floor() as usize).min(logs.len() - 2);
            let t = pos - k as f64;
            (logs[k] + (logs[k + 1] - logs[k]) * t).exp()
        })
        .collect();
    let total: f64 = weights.iter().sum();
    Some(weights.into_iter().map(|w| w / total).collect())
}

/// How one estimator fares on samples of a population of known size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorCheck {
    pub estimator: Estimator,
    /// Mean of the estimates over the replicates that defined one, over
    /// the truth (1: unbiased).
    pub mean_over_truth: f64,
    /// Their standard deviation over the truth.
    pub sd_over_truth: f64,
    /// Replicates where it was defined.
    pub defined: usize,
}

/// Draw `replicates` samples of `samples` MS starts from `population`
/// (probabilities, any order) with a seeded generator, and say how each
/// estimator's value compares with the population's true size.
pub fn check_estimators(
    population: &[f64],
    samples: usize,
    replicates: usize,
    seed: u64,
) -> Vec<EstimatorCheck> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut cumulative = Vec::with_capacity(population.len());
    let mut sum = 0.0;
    for &q in population {
        sum += q;
        cumulative.push(sum);
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); Estimator::ALL.len()];
    let mut labels = Vec::with_capacity(samples);
    for _ in 0..replicates {
        labels.clear();
        labels.extend((0..samples).map(|_| {
            let u: f64 = rng.random::<f64>() * sum;
            cumulative
                .partition_point(|&c| c < u)
                .min(population.len() - 1)
        }));
        let Some(e) = Estimates::of_labels(&labels, accumulation_step(samples)) else {
            continue;
        };
        for (k, estimator) in Estimator::ALL.into_iter().enumerate() {
            if let Some(v) = e.get(estimator) {
                values[k].push(v);
            }
        }
    }
    let truth = population.len() as f64;
    Estimator::ALL
        .into_iter()
        .zip(values)
        .map(|(estimator, v)| {
            let n = v.len().max(1) as f64;
            let mean = v.iter().sum::<f64>() / n;
            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
            EstimatorCheck {
                estimator,
                mean_over_truth: mean / truth,
                sd_over_truth: var.sqrt() / truth,
                defined: v.len(),
            }
        })
        .collect()
}

/// The expected number of distinct packings `n` samples see in
/// `population`: `sum_i 1 - (1 - p_i)^n`.
pub fn expected_observed(population: &[f64], samples: usize) -> f64 {
    population
        .iter()
        .map(|&p| -((samples as f64) * (-p).ln_1p()).exp_m1())
        .sum()
}

/// The size of the population shaped like `fractions` ([`stretched_population`])
/// in which `samples` samples are expected to see `observed` packings: a
/// richness estimate that assumes the shape. `None` when no size up to
/// `1000 observed` is rich enough, or the shape is unusable.
pub fn shape_matched_size(fractions: &[f64], samples: usize, observed: usize) -> Option<usize> {
    let seen = |classes: usize| {
        stretched_population(fractions, classes).map(|p| expected_observed(&p, samples))
    };
    let (mut lo, mut hi) = (observed.max(2), observed.max(2) * 1000);
    if seen(hi)? < observed as f64 {
        return None;
    }
    if seen(lo)? >= observed as f64 {
        return Some(lo);
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if seen(mid)? < observed as f64 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn formulas_on_a_hand_counted_sample() {
        // Counts 1,1,1,2,2,3,4,12: n = 26, S = 8, f1 = 3, f2 = 2, f3 = 1, f4 = 1.
        let f = Frequencies::of(&[1, 1, 1, 2, 2, 3, 4, 12, 0]).unwrap();
        assert_eq!(
            (f.samples, f.observed, f.f(1), f.f(2), f.f(3), f.f(4)),
            (26, 8, 3, 2, 1, 1)
        );
        let n = 26.0;
        let chao1 = 8.0 + (n - 1.0) / n * 3.0 * 2.0 / 6.0;
        assert!((f.chao1() - chao1).abs() < 1e-12);
        let ichao1 =
            chao1 + (n - 3.0) / (4.0 * n) * (3.0 - (n - 3.0) / (n - 1.0) * 2.0 * 1.0 / 2.0);
        assert!((f.ichao1() - ichao1).abs() < 1e-12);
        assert!((f.jackknife1() - (8.0 + 3.0 * 25.0 / 26.0)).abs() < 1e-12);
        let jack2 = 8.0 + 3.0 * 49.0 / 26.0 - 2.0 * 24f64.powi(2) / (26.0 * 25.0);
        assert!((f.jackknife2() - jack2).abs() < 1e-12);
        // ACE: rare = the seven seen <= 10 times, 14 samples, coverage 1 - 3/14;
        // sum k(k-1) f_k = 2*2 + 6 + 12 = 22.
        let coverage = 1.0 - 3.0 / 14.0;
        let cv2 = (7.0 / coverage * 22.0 / (14.0 * 13.0) - 1.0f64).max(0.0);
        let ace = 1.0 + 7.0 / coverage + 3.0 / coverage * cv2;
        assert!((f.ace().unwrap() - ace).abs() < 1e-12);
        // All singletons: no coverage, no ACE; a Chao1 that grows as f1^2.
        let all_once = Frequencies::of(&[1; 60]).unwrap();
        assert_eq!(all_once.ace(), None);
        assert!((all_once.chao1() - (60.0 + 59.0 / 60.0 * 60.0 * 59.0 / 2.0)).abs() < 1e-9);
        assert!(Frequencies::of(&[0, 0]).is_none());
    }

    #[test]
    fn a_sample_that_saw_everything_many_times_estimates_the_count() {
        let f = Frequencies::of(&[500, 400, 300, 200, 100, 50, 40, 30]).unwrap();
        for e in Estimator::ALL {
            // The curve's asymptote needs the samples' order, not counts.
            let expected = (e != Estimator::MichaelisMenten).then_some(8.0);
            assert_eq!(f.estimate(e), expected, "{e:?}");
        }
    }

    #[test]
    fn the_accumulation_curve_and_its_asymptote() {
        let labels = [3, 3, 1, 2, 3, 1, 4, 4];
        assert_eq!(accumulation(&labels, 3), vec![(3, 2), (6, 3), (8, 4)]);
        // An exact Michaelis-Menten curve is recovered.
        let curve: Vec<(usize, usize)> = (1..=20)
            .map(|k| {
                (
                    k * 1000,
                    (12_000.0 * (k * 1000) as f64 / (9_000.0 + (k * 1000) as f64)).round() as usize,
                )
            })
            .collect();
        let mm = MichaelisMenten::fit(&curve).unwrap();
        assert!((mm.s_max / 12_000.0 - 1.0).abs() < 1e-3, "{mm:?}");
        assert!((mm.half / 9_000.0 - 1.0).abs() < 3e-3, "{mm:?}");
        // A straight line has no asymptote.
        let line: Vec<(usize, usize)> = (1..=10).map(|k| (k * 100, k * 100)).collect();
        assert_eq!(MichaelisMenten::fit(&line), None);
    }

    /// Draw `n` labels from probabilities `p`.
    pub(crate) fn draw_labels(p: &[f64], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
        let mut cumulative = Vec::with_capacity(p.len());
        let mut sum = 0.0;
        for &q in p {
            sum += q;
            cumulative.push(sum);
        }
        (0..n)
            .map(|_| {
                let u: f64 = rng.random::<f64>() * sum;
                cumulative.partition_point(|&c| c < u).min(p.len() - 1)
            })
            .collect()
    }

    /// On a population of 500 packings falling over two decades, sampled
    /// far past its coverage (50,000 samples), every estimator lands on the
    /// truth; at a low coverage each falls short or overshoots in the known
    /// order (Chao1 <= iChao1, jackknife 1 <= jackknife 2 while singletons
    /// dominate).
    #[test]
    fn estimators_converge_with_coverage_and_keep_their_order() {
        let species = 500;
        let weights: Vec<f64> = (0..species)
            .map(|k| 10f64.powf(-2.0 * k as f64 / (species - 1) as f64))
            .collect();
        let total: f64 = weights.iter().sum();
        let p: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(36);
        let full = Estimates::of_labels(&draw_labels(&p, 50_000, &mut rng), 1_000).unwrap();
        for (e, v) in &full.values {
            assert!((v / species as f64 - 1.0).abs() < 0.02, "{e:?} = {v}");
        }
        let low = Estimates::of_labels(&draw_labels(&p, 600, &mut rng), 100).unwrap();
        let get = |e| low.get(e).unwrap();
        assert!(get(Estimator::Chao1) <= get(Estimator::IChao1));
        assert!(get(Estimator::Jackknife1) <= get(Estimator::Jackknife2));
        assert!(get(Estimator::Observed) < get(Estimator::Chao1));
        assert!(get(Estimator::Jackknife2) < 1.2 * species as f64, "{low:?}");
        let mm = low.michaelis_menten.expect("a bending curve");
        assert!(mm.s_max > low.observed as f64, "{mm:?}");
    }

    #[test]
    fn a_stretched_population_keeps_the_measured_spread() {
        let measured: Vec<f64> = (0..60)
            .map(|k| 10f64.powf(-3.0 * k as f64 / 59.0))
            .collect();
        let p = stretched_population(&measured, 12_000).unwrap();
        assert_eq!(p.len(), 12_000);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(p.windows(2).all(|w| w[0] >= w[1]), "most probable first");
        assert!(
            ((p[0] / p[11_999]).log10() - 3.0).abs() < 1e-9,
            "three decades as measured"
        );
        // Stretching to the measured size gives the measured fractions back.
        let back = stretched_population(&measured, 60).unwrap();
        let total: f64 = measured.iter().sum();
        for (b, m) in back.iter().zip(&measured) {
            assert!((b - m / total).abs() < 1e-12);
        }
        assert!(stretched_population(&[0.5], 10).is_none());
    }

    /// The check itself: on a small population sampled to saturation every
    /// estimator is unbiased; at a tenth of a sample per class, the observed
    /// count and Chao1 fall well short.
    #[test]
    fn checks_find_the_bias_they_should() {
        let p = stretched_population(&[0.3, 0.2, 0.1, 0.05, 0.01], 200).unwrap();
        for c in check_estimators(&p, 100_000, 5, 1) {
            assert!((c.mean_over_truth - 1.0).abs() < 0.01, "{c:?}");
        }
        let checks = check_estimators(&p, 20, 200, 2);
        let get = |e| checks.iter().find(|c| c.estimator == e).unwrap();
        assert!(get(Estimator::Observed).mean_over_truth < 0.1);
        assert!(get(Estimator::Chao1).mean_over_truth < 0.9);
        assert_eq!(get(Estimator::Observed).defined, 200);
    }

    /// The expected count is what sampling gives, and the shape-matched
    /// size finds a population's true size back from its expected count.
    #[test]
    fn the_shape_matched_size_finds_a_known_population() {
        let shape: Vec<f64> = (0..300)
            .map(|k| 10f64.powf(-2.5 * k as f64 / 299.0))
            .collect();
        let truth = stretched_population(&shape, 12_000).unwrap();
        let expected = expected_observed(&truth, 5_000);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let drawn = Estimates::of_labels(&draw_labels(&truth, 5_000, &mut rng), 1_000).unwrap();
        assert!(
            (drawn.observed as f64 / expected - 1.0).abs() < 0.02,
            "{} vs {expected}",
            drawn.observed
        );
        let matched = shape_matched_size(&shape, 5_000, expected.round() as usize).unwrap();
        assert!((matched as f64 / 12_000.0 - 1.0).abs() < 0.002, "{matched}");
        // From a sample's own count the match lands within a few percent.
        let matched = shape_matched_size(&shape, 5_000, drawn.observed).unwrap();
        assert!((matched as f64 / 12_000.0 - 1.0).abs() < 0.05, "{matched}");
    }
}
