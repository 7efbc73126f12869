//! What a census predicts about the packings it has not seen: the Chao1
//! estimate of the number of distinct packings (with its log-normal 95%
//! interval) and the Good-Turing probability that the next MS start lands
//! in a packing not seen yet. A count like "65 of the paper's 80" then
//! comes with what the sample itself says about the rest.
//!
//! Both read only the singletons `f1` (packings seen once) and doubletons
//! `f2` among `n` MS samples:
//! - Chao1, bias-corrected (Chao 1987; Colwell's EstimateS):
//!   `S = S_obs + (n - 1)/n f1 (f1 - 1) / (2 (f2 + 1))`, a lower bound on
//!   the richness when rare species are sampled as a Poisson process, with
//!   Chao's log-normal interval (a normal one above `S_obs` when a single
//!   singleton leaves the unseen part at 0);
//! - Good-Turing: the unseen probability mass is `f1 / n`.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Richness {
    /// Distinct packings seen.
    pub observed: usize,
    /// MS samples the counts add up to.
    pub samples: usize,
    /// Packings seen once, and twice.
    pub singletons: usize,
    pub doubletons: usize,
    /// The bias-corrected Chao1 estimate of the number of distinct packings.
    pub chao1: f64,
    /// Its 95% interval (log-normal, never below `observed`).
    pub chao1_ci95: [f64; 2],
    /// Good-Turing: the probability that one more MS start reaches a packing
    /// not seen yet.
    pub unseen_mass: f64,
}

/// Chao1's unseen part, bias-corrected: `(n - 1)/n f1 (f1 - 1) / (2 (f2 + 1))`.
pub(crate) fn chao1_unseen(samples: usize, f1: usize, f2: usize) -> f64 {
    let (n, f1, f2) = (samples as f64, f1 as f64, f2 as f64);
    (n - 1.0) / n * f1 * (f1 - 1.0) / (2.0 * (f2 + 1.0))
}

/// The richness estimates of `counts`, the samples of each packing seen
/// (zeros ignored); `None` without samples.
pub fn richness(counts: &[usize]) -> Option<Richness> {
    let counts: Vec<usize> = counts.iter().copied().filter(|&c| c > 0).collect();
    let n: usize = counts.iter().sum();
    if n == 0 {
        return None;
    }
    let observed = counts.len();
    let f1 = counts.iter().filter(|&&c| c == 1).count();
    let f2 = counts.iter().filter(|&&c| c == 2).count();
    let (n_f, f1_f, f2_f) = (n as f64, f1 as f64, f2 as f64);
    let factor = (n_f - 1.0) / n_f;
    let extra = chao1_unseen(n, f1, f2);
    let chao1 = observed as f64 + extra;
    // Variance of the bias-corrected form (EstimateS), then the log-normal
    // interval of Chao (1987) around the unseen part `extra`.
    let var = factor * f1_f * (f1_f - 1.0) / (2.0 * (f2_f + 1.0))
        + factor * factor * f1_f * (2.0 * f1_f - 1.0).powi(2) / (4.0 * (f2_f + 1.0).powi(2))
        + factor * factor * f1_f * f1_f * f2_f * (f1_f - 1.0).powi(2)
            / (4.0 * (f2_f + 1.0).powi(4));
    let s_obs = observed as f64;
    let ci = if extra > 0.0 && var > 0.0 {
        let k = (1.96 * (1.0 + var / (extra * extra)).ln().sqrt()).exp();
        [s_obs + extra / k, s_obs + extra * k]
    } else if var > 0.0 {
        // One singleton: the estimate is S_obs, but the log-normal form,
        // which scales with `extra`, would claim no uncertainty at all.
        // The normal interval above S_obs keeps the singleton's share.
        [s_obs, s_obs + 1.96 * var.sqrt()]
    } else {
        [s_obs, s_obs]
    };
    Some(Richness {
        observed,
        samples: n,
        singletons: f1,
        doubletons: f2,
        chao1,
        chao1_ci95: ci,
        unseen_mass: f1_f / n_f,
    })
}

impl std::fmt::Display for Richness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Chao1: {:.1} distinct packings (95% CI {:.1}-{:.1}) from {} seen, {} once and {} twice in {} MS samples; Good-Turing unseen probability {:.2e}",
            self.chao1,
            self.chao1_ci95[0],
            self.chao1_ci95[1],
            self.observed,
            self.singletons,
            self.doubletons,
            self.samples,
            self.unseen_mass
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_formula_on_a_small_sample() {
        // f1 = 2, f2 = 1, n = 7: 4 + (6/7) 2 / 4.
        let r = richness(&[1, 1, 2, 3, 0]).unwrap();
        assert_eq!(
            (r.observed, r.singletons, r.doubletons, r.samples),
            (4, 2, 1, 7)
        );
        assert!((r.chao1 - (4.0 + 6.0 / 7.0 * 0.5)).abs() < 1e-12);
        assert!(r.chao1_ci95[0] >= 4.0 && r.chao1_ci95[1] > r.chao1);
        assert!((r.unseen_mass - 2.0 / 7.0).abs() < 1e-15);
        assert!(richness(&[]).is_none() && richness(&[0, 0]).is_none());
    }

    #[test]
    fn one_singleton_leaves_the_estimate_at_the_count_but_not_its_interval() {
        // f1 = 1, f2 = 1, n = 8: extra 0, var = (7/8)^2 / 16.
        let r = richness(&[1, 2, 5]).unwrap();
        assert_eq!(r.chao1, 3.0);
        let half = 1.96 * (7.0 / 8.0) / 4.0;
        assert_eq!(r.chao1_ci95[0], 3.0);
        assert!((r.chao1_ci95[1] - (3.0 + half)).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn a_sample_that_saw_everything_predicts_nothing_unseen() {
        let r = richness(&[50, 40, 30, 20]).unwrap();
        assert_eq!(r.chao1, 4.0);
        assert_eq!(r.chao1_ci95, [4.0, 4.0]);
        assert_eq!(r.unseen_mass, 0.0);
    }

    /// Draw `n` samples from probabilities `p`; the counts per species.
    fn draw(p: &[f64], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
        let mut cumulative = Vec::with_capacity(p.len());
        let mut sum = 0.0;
        for &q in p {
            sum += q;
            cumulative.push(sum);
        }
        let mut counts = vec![0; p.len()];
        for _ in 0..n {
            let u: f64 = rng.random::<f64>() * sum;
            let k = cumulative.partition_point(|&c| c < u).min(p.len() - 1);
            counts[k] += 1;
        }
        counts
    }

    /// 80 packings with probabilities falling over four decades (the shape
    /// of the N = 6 census), 17,000 samples, 40 replicates: the sample sees
    /// fewer than 80, Chao1's interval holds the truth in most replicates,
    /// and Good-Turing's unseen mass tracks the mass truly missed.
    #[test]
    fn chao1_and_good_turing_on_samples_of_known_richness() {
        let species = 80;
        let weights: Vec<f64> = (0..species)
            .map(|k| 10f64.powf(-4.0 * k as f64 / (species - 1) as f64))
            .collect();
        let total: f64 = weights.iter().sum();
        let p: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(2026);
        let (mut covered, mut below, mut closer) = (0, 0, 0);
        let (mut gt_sum, mut missed_sum) = (0.0, 0.0);
        let replicates = 40;
        for _ in 0..replicates {
            let counts = draw(&p, 17_000, &mut rng);
            let r = richness(&counts).unwrap();
            let truth = species as f64;
            below += usize::from(r.observed < species);
            covered += usize::from(r.chao1_ci95[0] <= truth && truth <= r.chao1_ci95[1]);
            closer += usize::from((r.chao1 - truth).abs() <= (r.observed as f64 - truth).abs());
            gt_sum += r.unseen_mass;
            missed_sum += counts
                .iter()
                .zip(&p)
                .filter(|(c, _)| **c == 0)
                .map(|(_, q)| q)
                .sum::<f64>();
        }
        assert!(
            below >= replicates / 2,
            "the sample saw all 80 too often: {below}"
        );
        assert!(
            covered >= replicates * 8 / 10,
            "95% interval covered 80 in {covered} of {replicates}"
        );
        assert!(
            closer >= replicates * 8 / 10,
            "Chao1 nearer the truth in {closer} of {replicates}"
        );
        let ratio = gt_sum / missed_sum;
        eprintln!(
            "{replicates} replicates: saw fewer than 80 in {below}, interval held 80 in {covered}, \
             Chao1 nearer than the count in {closer}, Good-Turing / missed mass {ratio:.2}"
        );
        assert!(
            (0.5..2.0).contains(&ratio),
            "Good-Turing / truly missed mass = {ratio}"
        );
    }

    /// Probabilities of `species` packings falling geometrically over `decades`.
    fn falling(species: usize, decades: f64) -> Vec<f64> {
        let weights: Vec<f64> = (0..species)
            .map(|k| 10f64.powf(-decades * k as f64 / (species - 1) as f64))
            .collect();
        let total: f64 = weights.iter().sum();
        weights.iter().map(|w| w / total).collect()
    }

    /// The N = 12 census's shape: the paper's ~12,000 packings, sampled 920
    /// times (the census so far: 836 seen, 765 once, 63 twice) and 5,000
    /// times, with probabilities falling over 2 and over 4 decades. Most
    /// seen packings are seen once. Chao1 then says more exist than were
    /// seen, but its whole 95% interval lies below the truth: at this
    /// coverage it is a floor, not an estimate. Good-Turing's unseen mass
    /// stays right.
    #[test]
    fn at_the_n12_coverage_chao1_is_a_floor_and_good_turing_holds() {
        let species = 12_000;
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for decades in [2.0, 4.0] {
            let p = falling(species, decades);
            for samples in [920, 5_000] {
                let counts = draw(&p, samples, &mut rng);
                let r = richness(&counts).unwrap();
                let missed: f64 = counts
                    .iter()
                    .zip(&p)
                    .filter(|(c, _)| **c == 0)
                    .map(|(_, q)| q)
                    .sum();
                eprintln!(
                    "{decades} decades, {samples} samples: {} seen ({} once, {} twice), Chao1 {:.0} ({:.0}-{:.0}), unseen mass {:.3} (truly missed {missed:.3})",
                    r.observed,
                    r.singletons,
                    r.doubletons,
                    r.chao1,
                    r.chao1_ci95[0],
                    r.chao1_ci95[1],
                    r.unseen_mass
                );
                assert!(
                    r.singletons * 2 > r.observed,
                    "most seen packings are seen once"
                );
                assert!(r.chao1 > 1.2 * r.observed as f64, "Chao1 says more exist");
                assert!(
                    r.chao1_ci95[1] < species as f64,
                    "the interval reaches the truth: {:?}",
                    r.chao1_ci95
                );
                assert!(
                    (r.unseen_mass / missed - 1.0).abs() < 0.15,
                    "Good-Turing {} against {missed}",
                    r.unseen_mass
                );
            }
        }
    }

    /// What 920 samples cannot tell apart: 12,000 packings over 2 decades
    /// and 30,000 over 4 give samples of the same shape, and Chao1
    /// intervals that overlap, so the census so far cannot choose between
    /// the paper's 12,000 and 2.5 times more.
    #[test]
    fn at_920_samples_12000_and_30000_packings_look_alike() {
        let mut rng = ChaCha8Rng::seed_from_u64(920);
        let a = richness(&draw(&falling(12_000, 2.0), 920, &mut rng)).unwrap();
        let b = richness(&draw(&falling(30_000, 4.0), 920, &mut rng)).unwrap();
        eprintln!("12,000: {a:?}\n30,000: {b:?}");
        assert!(a.chao1_ci95[0] < b.chao1_ci95[1] && b.chao1_ci95[0] < a.chao1_ci95[1]);
        assert!((a.observed as f64 / b.observed as f64 - 1.0).abs() < 0.1);
    }
}
