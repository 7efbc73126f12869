//! Measures of a basin map's boundaries: the boundary fraction, the basin
//! entropy `S_b` and the boundary basin entropy `S_bb` (Daza, Wagemakers,
//! Georgeot, Guery-Odelin and Sanjuan, Sci. Rep. 6, 31416, 2016), and the
//! uncertainty exponent `alpha` (Grebogi, McDonald, Ott and Yorke, Phys.
//! Lett. A 99, 415, 1983).
//!
//! - Entropies: the map is cut into boxes of `box_side x box_side` pixels
//!   (a partial box at the right or bottom edge is left out). In box `i`,
//!   `p_ij` is the share of its computed pixels with outcome `j`, and
//!   `S_i = -sum_j p_ij ln p_ij`. `S_b` is the mean of `S_i` over all boxes,
//!   `S_bb` the mean over the boxes that hold more than one outcome (the
//!   boundary boxes), and the boundary fraction is their share. `S_bb >
//!   ln 2` is Daza et al.'s sufficient condition for a fractal boundary.
//! - Uncertainty: a start is uncertain at `eps` when one of its `K` nudged
//!   copies, the free disk moved by `eps` ([`NudgeScope::Free`]), ends
//!   elsewhere. The uncertain fraction `f(eps) ~ eps^alpha` is fitted on a
//!   log-log plot; `alpha = 1` for a smooth boundary, `alpha < 1` for a
//!   fractal one (`alpha = D - d`, `d` the boundary's box dimension).

use serde::{Deserialize, Serialize};

use super::determinacy::Share;
use super::map::BasinMap;
use crate::engine::{Control, Engine};
use crate::error::BasinsError;
use crate::model::nudge::{self, EndState, NudgeScope};
use crate::scene::Scene;

/// Daza et al.'s box side, in pixels.
pub const DEFAULT_BOX: u32 = 5;

/// Nudges of the free disk per start and perturbation size in the
/// uncertainty study (`basins measure --directions`).
pub const DEFAULT_DIRECTIONS: usize = 4;

/// The entropies of a map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasinEntropy {
    pub box_side: u32,
    /// Boxes with at least one computed pixel.
    pub boxes: usize,
    pub boundary_boxes: usize,
    /// `boundary_boxes / boxes`.
    pub boundary_fraction: f64,
    /// Share of computed pixels with a 4-neighbour of another outcome.
    pub boundary_pixels: f64,
    pub s_b: f64,
    /// NaN when no box is on a boundary.
    pub s_bb: f64,
    /// Distinct outcomes on the map.
    pub outcomes: usize,
}

impl BasinEntropy {
    /// Daza et al.'s log 2 criterion: a boundary this mixed is fractal.
    pub fn fractal_by_log2(&self) -> bool {
        self.s_bb > std::f64::consts::LN_2
    }
}

/// The outcome each pixel of `map` shows in the entropies: its microstate,
/// or "unstable" or "failed" (`None`: not computed).
pub fn outcome_labels(map: &BasinMap) -> Vec<Option<u64>> {
    map.pixels
        .iter()
        .map(|p| p.run.as_ref().map(|_| p.outcome.key()))
        .collect()
}

/// The entropies of a `width x height` field of outcomes (row-major, `None`:
/// not computed, left out of its box).
pub fn basin_entropy(
    labels: &[Option<u64>],
    width: u32,
    height: u32,
    box_side: u32,
) -> BasinEntropy {
    assert_eq!(
        labels.len(),
        (width * height) as usize,
        "one label per pixel"
    );
    let b = box_side.max(1);
    let at = |c: u32, r: u32| labels[(r * width + c) as usize];
    let (mut boxes, mut boundary, mut sum, mut sum_boundary) = (0usize, 0usize, 0f64, 0f64);
    for by in 0..height / b {
        for bx in 0..width / b {
            let mut counts: std::collections::BTreeMap<u64, usize> = Default::default();
            for r in by * b..(by + 1) * b {
                for c in bx * b..(bx + 1) * b {
                    if let Some(l) = at(c, r) {
                        *counts.entry(l).or_default() += 1;
                    }
                }
            }
            let total: usize = counts.values().sum();
            if total == 0 {
                continue;
            }
            let s: f64 = counts
                .values()
                .map(|&k| {
                    let p = k as f64 / total as f64;
                    -p * p.ln()
                })
                .sum();
            boxes += 1;
            sum += s;
            if counts.len() > 1 {
                boundary += 1;
                sum_boundary += s;
            }
        }
    }
    let (mut edge, mut computed) = (0usize, 0usize);
    let mut distinct = std::collections::BTreeSet::new();
    for r in 0..height {
        for c in 0..width {
            let Some(l) = at(c, r) else { continue };
            computed += 1;
            distinct.insert(l);
            let neighbours = [
                (c > 0).then(|| at(c - 1, r)),
                (c + 1 < width).then(|| at(c + 1, r)),
                (r > 0).then(|| at(c, r - 1)),
                (r + 1 < height).then(|| at(c, r + 1)),
            ];
            if neighbours
                .into_iter()
                .flatten()
                .flatten()
                .any(|other| other != l)
            {
                edge += 1;
            }
        }
    }
    let ratio = |a: f64, b: usize| if b == 0 { f64::NAN } else { a / b as f64 };
    BasinEntropy {
        box_side: b,
        boxes,
        boundary_boxes: boundary,
        boundary_fraction: ratio(boundary as f64, boxes),
        boundary_pixels: ratio(edge as f64, computed),
        s_b: ratio(sum, boxes),
        s_bb: ratio(sum_boundary, boundary),
        outcomes: distinct.len(),
    }
}

/// The entropies of a computed map.
pub fn map_entropy(map: &BasinMap, box_side: u32) -> BasinEntropy {
    let s = &map.scene.slice;
    basin_entropy(&outcome_labels(map), s.width, s.height, box_side)
}

/// The uncertain fraction at one perturbation size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertaintyPoint {
    pub eps: f64,
    pub uncertain: Share,
}

/// `log10 f = alpha log10 eps + intercept`, least squares over the points
/// with an uncertain start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertaintyFit {
    pub alpha: f64,
    pub intercept: f64,
    /// Standard error of `alpha` (NaN with two points).
    pub alpha_se: f64,
    pub points_used: usize,
}

/// Fit the uncertainty exponent; `None` with fewer than two usable points.
pub fn fit_uncertainty(points: &[UncertaintyPoint]) -> Option<UncertaintyFit> {
    let xy: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.uncertain.count > 0 && p.eps > 0.0)
        .map(|p| (p.eps.log10(), p.uncertain.fraction.log10()))
        .collect();
    let m = xy.len();
    if m < 2 {
        return None;
    }
    let mf = m as f64;
    let mx = xy.iter().map(|p| p.0).sum::<f64>() / mf;
    let my = xy.iter().map(|p| p.1).sum::<f64>() / mf;
    let sxx: f64 = xy.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = xy.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx == 0.0 {
        return None;
    }
    let alpha = sxy / sxx;
    let intercept = my - alpha * mx;
    let alpha_se = if m > 2 {
        let rss: f64 = xy
            .iter()
            .map(|p| (p.1 - intercept - alpha * p.0).powi(2))
            .sum();
        (rss / (mf - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    Some(UncertaintyFit {
        alpha,
        intercept,
        alpha_se,
        points_used: m,
    })
}

/// [`fit_uncertainty`] of `f(eps) - floor` (see
/// [`UncertaintyReport::fit_above_floor`]).
pub fn fit_above(points: &[UncertaintyPoint], floor: f64) -> Option<UncertaintyFit> {
    let excess: Vec<UncertaintyPoint> = points
        .iter()
        .filter(|p| p.uncertain.fraction > floor)
        .map(|p| UncertaintyPoint {
            eps: p.eps,
            uncertain: Share {
                fraction: p.uncertain.fraction - floor,
                ..p.uncertain
            },
        })
        .collect();
    fit_uncertainty(&excess)
}

/// Perturbation sizes from `1e-15` up to a pixel: every third decade, then
/// the pixel's side.
pub fn default_eps(pixel: f64) -> Vec<f64> {
    let mut eps: Vec<f64> = [-15, -12, -9, -6, -3]
        .into_iter()
        .map(|e| 10f64.powi(e))
        .filter(|&e| e < 0.5 * pixel)
        .collect();
    eps.push(pixel);
    eps
}

/// The uncertainty study of a slice: the map itself (which also gives the
/// entropies), then `nudges` nudges of the free disk at every `eps`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct UncertaintyReport {
    pub title: String,
    pub nudges: usize,
    pub points: Vec<UncertaintyPoint>,
    /// The fit over every size.
    pub fit: Option<UncertaintyFit>,
    /// The fit of `f(eps) - f_0` over the sizes where it is positive, `f_0`
    /// the round-off floor (the undetermined share): the boundary's own
    /// exponent once the starts that round-off decides at every `eps` are
    /// taken out (`None` without nudges, or with fewer than two such sizes).
    #[serde(default)]
    pub fit_above_floor: Option<UncertaintyFit>,
    pub entropy: BasinEntropy,
    /// The map's own round-off floor (every coordinate by a few ulp), when
    /// the scene asks for nudges.
    pub undetermined: Option<Share>,
    pub engine: String,
    pub elapsed_s: f64,
}

/// Run the uncertainty study of `scene` (its map at its own nudges, then
/// `nudges` free-disk nudges at each of `eps`); `done(k)` is told after each
/// perturbation size. An interrupt returns [`BasinsError::Interrupted`].
pub fn uncertainty(
    scene: &Scene,
    engine: &dyn Engine,
    eps: &[f64],
    nudges: usize,
    box_side: u32,
    control: &Control,
    done: &dyn Fn(usize),
) -> Result<UncertaintyReport, BasinsError> {
    scene.check()?;
    if nudges == 0 {
        return Err(BasinsError::invalid(
            "the uncertainty exponent needs at least one nudge per start",
        ));
    }
    if let Some(bad) = eps.iter().find(|e| !(e.is_finite() && **e > 0.0)) {
        return Err(BasinsError::invalid(format!(
            "perturbation size {bad} is not a positive number"
        )));
    }
    let started = web_time::Instant::now();
    let map = super::map::compute_map(
        scene,
        engine,
        crate::model::classify::Catalogue::new(&scene.system),
        control,
    )?;
    if map.pixels.iter().any(|p| p.run.is_none()) {
        return Err(BasinsError::Interrupted);
    }
    let system = &scene.system;
    let tol = nudge::same_position_tol(engine.precision());
    let own: Vec<EndState> = map
        .pixels
        .iter()
        .map(|p| EndState::of(system, p.run.as_ref().expect("checked above")))
        .collect();
    let starts = scene.slice.initial_conditions();
    let w = 2 * system.n();
    let mut points = Vec::with_capacity(eps.len());
    for (k, &e) in eps.iter().enumerate() {
        // The own run is already known: run the nudged copies only.
        let free = NudgeScope::Free {
            free: scene.slice.free,
        };
        let nudged = nudge::copies(&starts, w, nudges, e, free);
        let batch = crate::engine::Batch {
            system,
            protocol: &scene.protocol,
            initial: &nudged,
        };
        let runs = engine.run(&batch, control)?;
        let mut uncertain = 0;
        for (p, group) in runs.chunks(nudges).enumerate() {
            let ends: Option<Vec<EndState>> = group
                .iter()
                .map(|r| r.as_ref().map(|run| EndState::of(system, run)))
                .collect();
            let Some(ends) = ends else {
                return Err(BasinsError::Interrupted);
            };
            if ends.iter().any(|end| !end.same_as(&own[p], tol)) {
                uncertain += 1;
            }
        }
        points.push(UncertaintyPoint {
            eps: e,
            uncertain: Share::of(uncertain, own.len()),
        });
        done(k + 1);
    }
    let fit = fit_uncertainty(&points);
    let undetermined = map.summary().undetermined;
    let fit_above_floor = undetermined.and_then(|u| fit_above(&points, u.fraction));
    Ok(UncertaintyReport {
        fit_above_floor,
        title: scene.title.clone(),
        nudges,
        entropy: map_entropy(&map, box_side),
        undetermined,
        points,
        fit,
        engine: engine.describe(),
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn a_straight_boundary_through_boxes_has_the_binary_entropy() {
        // 20 x 20, outcome 0 left of column 12: the boxes of columns 10-14
        // hold 2 columns of 0 and 3 of 1.
        let labels: Vec<Option<u64>> = (0..400).map(|k| Some((k % 20 >= 12) as u64)).collect();
        let e = basin_entropy(&labels, 20, 20, 5);
        let s = -(0.4f64 * 0.4f64.ln() + 0.6 * 0.6f64.ln());
        assert_eq!((e.boxes, e.boundary_boxes), (16, 4));
        assert!((e.s_bb - s).abs() < 1e-12, "{e:?}");
        assert!((e.s_b - s / 4.0).abs() < 1e-12, "{e:?}");
        assert!((e.boundary_fraction - 0.25).abs() < 1e-12);
        // Columns 11 and 12 touch the boundary.
        assert!((e.boundary_pixels - 0.1).abs() < 1e-12, "{e:?}");
        assert!(!e.fractal_by_log2());
        // Aligned with the box edges, no box is mixed.
        let aligned: Vec<Option<u64>> = (0..400).map(|k| Some((k % 20 >= 10) as u64)).collect();
        let e = basin_entropy(&aligned, 20, 20, 5);
        assert_eq!((e.s_b, e.boundary_boxes), (0.0, 0));
        assert!(e.s_bb.is_nan());
    }

    #[test]
    fn a_checkerboard_has_log_2_everywhere() {
        let labels: Vec<Option<u64>> = (0..400)
            .map(|k| Some(((k % 20 + k / 20) % 2) as u64))
            .collect();
        let e = basin_entropy(&labels, 20, 20, 4);
        assert!((e.s_b - std::f64::consts::LN_2).abs() < 1e-12);
        assert!((e.s_bb - std::f64::consts::LN_2).abs() < 1e-12);
        assert_eq!(e.boundary_pixels, 1.0);
        // Odd boxes: 12 of one colour and 13 of the other.
        let e = basin_entropy(&labels, 20, 20, 5);
        let s = -(0.48f64 * 0.48f64.ln() + 0.52 * 0.52f64.ln());
        assert!((e.s_b - s).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn random_pixels_approach_log_k_less_the_sampling_bias() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let labels: Vec<Option<u64>> = (0..200 * 200)
            .map(|_| Some(rng.random_range(0..3u64)))
            .collect();
        let e = basin_entropy(&labels, 200, 200, 5);
        // Miller-Madow: E[S] ~ ln k - (k - 1) / (2 n), n = 25 pixels a box.
        let expected = 3f64.ln() - 2.0 / 50.0;
        assert!((e.s_b - expected).abs() < 0.01, "{e:?} vs {expected}");
        assert!(e.fractal_by_log2());
        assert_eq!(e.outcomes, 3);
    }

    #[test]
    fn uncomputed_pixels_are_left_out_of_their_box() {
        let mut labels: Vec<Option<u64>> = vec![Some(0); 100];
        labels[0] = None;
        labels[1] = Some(1);
        let e = basin_entropy(&labels, 10, 10, 5);
        let s = -(1.0 / 24.0 * (1.0f64 / 24.0).ln() + 23.0 / 24.0 * (23.0f64 / 24.0).ln());
        assert!((e.s_bb - s).abs() < 1e-12, "{e:?}");
        assert_eq!(e.boxes, 4);
    }

    /// Uncertain fractions of `outcome` over random starts in the unit
    /// square, nudged as the maps' free disk is.
    fn synthetic(
        outcome: impl Fn(f64, f64) -> u64,
        eps: &[f64],
        count: usize,
    ) -> Vec<UncertaintyPoint> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let starts: Vec<[f64; 2]> = (0..count)
            .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
            .collect();
        eps.iter()
            .map(|&e| {
                let uncertain = starts
                    .iter()
                    .filter(|s| {
                        let own = outcome(s[0], s[1]);
                        (1..=4).any(|j| {
                            let n = nudge::nudge(&s[..], j, 4, e, NudgeScope::Free { free: 0 });
                            outcome(n[0], n[1]) != own
                        })
                    })
                    .count();
                UncertaintyPoint {
                    eps: e,
                    uncertain: Share::of(uncertain, starts.len()),
                }
            })
            .collect()
    }

    const EPS: [f64; 5] = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2];

    #[test]
    fn a_smooth_boundary_has_alpha_one() {
        let eps = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2];
        let fit =
            fit_uncertainty(&synthetic(|x, y| (x + 0.3 * y > 0.6) as u64, &eps, 400_000)).unwrap();
        assert!((fit.alpha - 1.0).abs() < 0.05, "{fit:?}");
    }

    #[test]
    fn a_cantor_boundary_has_alpha_one_minus_its_dimension() {
        // Outcome: the parity of the first ternary digit of x that is 1; the
        // boundary is a middle-thirds Cantor set times [0, 1], so alpha = 2
        // - (1 + ln 2 / ln 3) = 0.369.
        let cantor = |x: f64, _y: f64| {
            let mut v = x;
            for depth in 0..34u64 {
                v *= 3.0;
                let d = v.floor();
                v -= d;
                if d == 1.0 {
                    return depth % 2;
                }
            }
            2
        };
        let fit = fit_uncertainty(&synthetic(cantor, &EPS, 40_000)).unwrap();
        let expected = 1.0 - 2f64.ln() / 3f64.ln();
        assert!((fit.alpha - expected).abs() < 0.05, "{fit:?} vs {expected}");
    }

    #[test]
    fn riddled_basins_have_alpha_near_zero() {
        // A different outcome in every cell of side 1e-7: at every eps above
        // it almost every start is uncertain.
        let riddled = |x: f64, y: f64| {
            let (i, j) = ((x * 1e7) as u64, (y * 1e7) as u64);
            (i.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ j.wrapping_mul(0xC2B2_AE3D_27D4_EB4F)) >> 63
        };
        let fit = fit_uncertainty(&synthetic(riddled, &EPS, 40_000)).unwrap();
        assert!(fit.alpha.abs() < 0.02, "{fit:?}");
    }

    #[test]
    fn the_fit_recovers_a_power_law_and_needs_two_points() {
        let points: Vec<UncertaintyPoint> = [1e-12, 1e-9, 1e-6, 1e-3]
            .iter()
            .map(|&e: &f64| {
                let f = 0.5 * e.powf(0.7);
                UncertaintyPoint {
                    eps: e,
                    uncertain: Share {
                        count: 1,
                        of: 1,
                        fraction: f,
                        ci95: [f, f],
                    },
                }
            })
            .collect();
        let fit = fit_uncertainty(&points).unwrap();
        assert!((fit.alpha - 0.7).abs() < 1e-12);
        assert!((fit.intercept - 0.5f64.log10()).abs() < 1e-12);
        assert!(fit.alpha_se < 1e-9);
        assert!(fit_uncertainty(&points[..1]).is_none());
        // A floor under the same law: taken out, the exponent comes back.
        let floored: Vec<UncertaintyPoint> = points
            .iter()
            .map(|p| UncertaintyPoint {
                uncertain: Share {
                    fraction: p.uncertain.fraction + 1e-7,
                    ..p.uncertain
                },
                ..*p
            })
            .collect();
        let fit = fit_above(&floored, 1e-7).unwrap();
        assert!((fit.alpha - 0.7).abs() < 1e-6, "{fit:?}");
        assert!(fit_uncertainty(&floored).unwrap().alpha < 0.6);
    }
}
