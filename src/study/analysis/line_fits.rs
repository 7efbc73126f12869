//! Straight lines through a cloud where both axes scatter: the four
//! classical slopes and their bootstrap intervals.
//!
//! fig4 fits `log V_c` against `log P_n` over packings, and neither axis is
//! exact: `P_n` is a census fraction and `V_c` a core resolved to a radii
//! ladder, and the two are only weakly correlated (r ~ 0.4-0.5 at N = 6).
//! With a weak correlation the methods disagree by large factors, and they
//! disagree in a known way: with `r` the correlation, the reduced major
//! axis slope is `OLS / |r|` and the inverse fit's is `OLS / r^2`. The paper
//! names no method, so `basins` reports all four.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How a line is fitted through `(x, y)` points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LineFitMethod {
    /// Ordinary least squares of `y` on `x`: right when only `y` scatters;
    /// attenuated towards 0 by the scatter in `x` (by `var x_true / var x`).
    Ols,
    /// Least squares of `x` on `y`, inverted: right when only `x` scatters.
    InverseOls,
    /// Reduced major axis (geometric mean regression): slope `sd y / sd x`
    /// with the sign of the covariance. Right when both axes scatter in
    /// proportion to their spreads.
    ReducedMajorAxis,
    /// Orthogonal regression (total least squares): the first principal
    /// axis. Right when both axes scatter by the same amount in their units.
    Orthogonal,
}

impl LineFitMethod {
    pub const ALL: [LineFitMethod; 4] = [
        LineFitMethod::Ols,
        LineFitMethod::InverseOls,
        LineFitMethod::ReducedMajorAxis,
        LineFitMethod::Orthogonal,
    ];

    /// A label for figures and tables.
    pub fn label(self) -> &'static str {
        match self {
            LineFitMethod::Ols => "OLS",
            LineFitMethod::InverseOls => "inverse OLS",
            LineFitMethod::ReducedMajorAxis => "reduced major axis",
            LineFitMethod::Orthogonal => "orthogonal (TLS)",
        }
    }

    /// The slope through the centred sums `m`; `None` where the method is
    /// undefined (no spread in `x`, or no covariance for the inverse and
    /// orthogonal fits).
    pub fn slope(self, m: &Moments) -> Option<f64> {
        let slope = match self {
            LineFitMethod::Ols => m.sxy / m.sxx,
            LineFitMethod::InverseOls => m.syy / m.sxy,
            LineFitMethod::ReducedMajorAxis => (m.syy / m.sxx).sqrt().copysign(m.sxy),
            LineFitMethod::Orthogonal => {
                let d = m.syy - m.sxx;
                (d + d.hypot(2.0 * m.sxy)) / (2.0 * m.sxy)
            }
        };
        let needs_covariance =
            matches!(self, LineFitMethod::InverseOls | LineFitMethod::Orthogonal);
        let covariance_vanishes = m.sxy.abs() <= 1e-14 * (m.sxx * m.syy).sqrt();
        (slope.is_finite() && !(needs_covariance && covariance_vanishes)).then_some(slope)
    }
}

/// Means and centred sums of squares of a point cloud.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    pub points: usize,
    pub mean_x: f64,
    pub mean_y: f64,
    pub sxx: f64,
    pub syy: f64,
    pub sxy: f64,
}

impl Moments {
    /// The moments of `points`; `None` with fewer than two points, a
    /// non-finite coordinate, or no spread in `x` (all `x` equal to
    /// rounding), where no slope is defined.
    pub fn of(points: &[(f64, f64)]) -> Option<Moments> {
        if points.len() < 2 || points.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return None;
        }
        let n = points.len() as f64;
        let mean_x = points.iter().map(|p| p.0).sum::<f64>() / n;
        let mean_y = points.iter().map(|p| p.1).sum::<f64>() / n;
        let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
        for &(x, y) in points {
            let (dx, dy) = (x - mean_x, y - mean_y);
            sxx += dx * dx;
            syy += dy * dy;
            sxy += dx * dy;
        }
        // Relative test: equal x to rounding leave every slope undefined.
        if sxx <= 1e-24 * (1.0 + mean_x * mean_x) * n {
            return None;
        }
        Some(Moments {
            points: points.len(),
            mean_x,
            mean_y,
            sxx,
            syy,
            sxy,
        })
    }

    /// Pearson's correlation coefficient.
    pub fn r(&self) -> f64 {
        if self.syy == 0.0 {
            return 0.0;
        }
        self.sxy / (self.sxx * self.syy).sqrt()
    }
}

/// One method's line `y = intercept + slope x` (through the centroid).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    pub method: LineFitMethod,
    pub slope: f64,
    pub intercept: f64,
    /// 95% percentile bootstrap interval of the slope over resampled points;
    /// `None` when fewer than 90% of the resamples gave a slope.
    pub interval: Option<[f64; 2]>,
}

impl LineFit {
    pub fn at(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

/// Every method's line through one cloud, with the correlation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFits {
    pub points: usize,
    /// Pearson's r of the points.
    pub r: f64,
    /// 95% bootstrap interval of r.
    pub r_interval: Option<[f64; 2]>,
    /// Standard deviations of x and y.
    pub sd_x: f64,
    pub sd_y: f64,
    /// Bootstrap resamples drawn and the seed that drew them.
    pub resamples: usize,
    pub seed: u64,
    /// One line per method, in [`LineFitMethod::ALL`]'s order (a method
    /// whose slope is undefined is left out).
    pub fits: Vec<LineFit>,
}

impl LineFits {
    /// The line of `method`, if it is defined on these points.
    pub fn get(&self, method: LineFitMethod) -> Option<&LineFit> {
        self.fits.iter().find(|f| f.method == method)
    }
}

/// Bootstrap resamples [`fit_lines`] draws by default.
pub const BOOTSTRAP_RESAMPLES: usize = 2_000;

/// All four lines through `points` with `resamples` bootstrap resamples
/// (points drawn with replacement) from `seed` for their intervals; `None`
/// when [`Moments::of`] finds no slope defined.
pub fn fit_lines(points: &[(f64, f64)], resamples: usize, seed: u64) -> Option<LineFits> {
    let moments = Moments::of(points)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut slopes: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); LineFitMethod::ALL.len()];
    let mut rs = Vec::with_capacity(resamples);
    let mut sample = Vec::with_capacity(points.len());
    for _ in 0..resamples {
        sample.clear();
        sample.extend((0..points.len()).map(|_| points[rng.random_range(0..points.len())]));
        let Some(m) = Moments::of(&sample) else {
            continue;
        };
        rs.push(m.r());
        for (k, method) in LineFitMethod::ALL.into_iter().enumerate() {
            if let Some(s) = method.slope(&m) {
                slopes[k].push(s);
            }
        }
    }
    let fits = LineFitMethod::ALL
        .into_iter()
        .zip(slopes)
        .filter_map(|(method, mut drawn)| {
            let slope = method.slope(&moments)?;
            Some(LineFit {
                method,
                slope,
                intercept: moments.mean_y - slope * moments.mean_x,
                interval: percentile_interval(&mut drawn, resamples),
            })
        })
        .collect();
    let n = moments.points as f64;
    Some(LineFits {
        points: moments.points,
        r: moments.r(),
        r_interval: percentile_interval(&mut rs, resamples),
        sd_x: (moments.sxx / (n - 1.0)).sqrt(),
        sd_y: (moments.syy / (n - 1.0)).sqrt(),
        resamples,
        seed,
        fits,
    })
}

/// The 2.5% and 97.5% quantiles of `drawn`, if at least 90% of the
/// `resamples` gave a value (fewer would bias the interval).
fn percentile_interval(drawn: &mut [f64], resamples: usize) -> Option<[f64; 2]> {
    if resamples == 0 || drawn.len() * 10 < resamples * 9 {
        return None;
    }
    drawn.sort_by(f64::total_cmp);
    let at = |q: f64| {
        let pos = q * (drawn.len() - 1) as f64;
        let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
        drawn[lo] + (drawn[hi] - drawn[lo]) * (pos - lo as f64)
    };
    Some([at(0.025), at(0.975)])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    /// `n` points on `y = 2 + slope x_true`, `x_true ~ N(0, sd_x)`, seen with
    /// Gaussian noise of `noise_x` on x and `noise_y` on y.
    fn cloud(
        n: usize,
        slope: f64,
        sd_x: f64,
        noise_x: f64,
        noise_y: f64,
        seed: u64,
    ) -> Vec<(f64, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let unit = Normal::new(0.0, 1.0).unwrap();
        (0..n)
            .map(|_| {
                let x = sd_x * unit.sample(&mut rng);
                (
                    x + noise_x * unit.sample(&mut rng),
                    2.0 + slope * x + noise_y * unit.sample(&mut rng),
                )
            })
            .collect()
    }

    fn slope(points: &[(f64, f64)], method: LineFitMethod) -> f64 {
        method.slope(&Moments::of(points).unwrap()).unwrap()
    }

    #[test]
    fn every_method_is_exact_on_a_line() {
        let line: Vec<(f64, f64)> = (0..7)
            .map(|k| (k as f64 * 0.3 - 1.0, 5.0 - 7.5 * (k as f64 * 0.3 - 1.0)))
            .collect();
        let fits = fit_lines(&line, 200, 3).unwrap();
        assert_eq!(fits.fits.len(), 4);
        for f in &fits.fits {
            assert!((f.slope + 7.5).abs() < 1e-12, "{:?}", f);
            assert!((f.intercept - 5.0).abs() < 1e-12, "{:?}", f);
            let [lo, hi] = f.interval.unwrap();
            assert!(
                (lo + 7.5).abs() < 1e-9 && (hi + 7.5).abs() < 1e-9,
                "{:?}",
                f
            );
        }
        assert!((fits.r + 1.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_clouds_give_no_slope() {
        assert!(fit_lines(&[(1.0, 1.0)], 10, 1).is_none());
        assert!(fit_lines(&[(0.5, 1.0), (0.5, 3.0)], 10, 1).is_none());
        assert!(fit_lines(&[(0.0, 1.0), (f64::NAN, 3.0)], 10, 1).is_none());
        // A flat cloud: OLS and the reduced major axis say 0, the inverse
        // and orthogonal fits are undefined (no covariance) or 0.
        let flat = fit_lines(&[(0.0, 1.0), (1.0, 1.0), (2.0, 1.0)], 10, 1).unwrap();
        assert_eq!(flat.get(LineFitMethod::Ols).unwrap().slope, 0.0);
        assert!(flat.get(LineFitMethod::InverseOls).is_none());
    }

    /// Noise only in x: OLS is attenuated by the reliability ratio
    /// `sd_x^2 / (sd_x^2 + noise^2)`, as errors-in-variables theory says, and
    /// the inverse fit is unbiased.
    #[test]
    fn ols_is_attenuated_by_noise_in_x_as_theory_says() {
        let (lambda, sd_x, noise) = (7.5, 0.6, 0.45);
        let pts = cloud(200_000, lambda, sd_x, noise, 0.0, 11);
        let reliability = sd_x * sd_x / (sd_x * sd_x + noise * noise);
        let ols = slope(&pts, LineFitMethod::Ols);
        assert!(
            (ols / (lambda * reliability) - 1.0).abs() < 0.01,
            "OLS {ols}, theory {}",
            lambda * reliability
        );
        let inverse = slope(&pts, LineFitMethod::InverseOls);
        assert!((inverse / lambda - 1.0).abs() < 0.01, "inverse {inverse}");
        // And with the relations between the methods: RMA = OLS / |r|,
        // inverse = OLS / r^2.
        let m = Moments::of(&pts).unwrap();
        let rma = slope(&pts, LineFitMethod::ReducedMajorAxis);
        assert!((rma - ols / m.r().abs()).abs() < 1e-9 * rma.abs());
        assert!((inverse - ols / (m.r() * m.r())).abs() < 1e-9 * inverse.abs());
    }

    /// Noise only in y: OLS is unbiased and the inverse fit overshoots by
    /// `1 + noise^2 / (lambda sd_x)^2`.
    #[test]
    fn inverse_ols_overshoots_with_noise_in_y_as_theory_says() {
        let (lambda, sd_x, noise) = (3.0, 0.6, 2.0);
        let pts = cloud(200_000, lambda, sd_x, 0.0, noise, 12);
        let ols = slope(&pts, LineFitMethod::Ols);
        assert!((ols / lambda - 1.0).abs() < 0.01, "OLS {ols}");
        let theory = lambda * (1.0 + noise * noise / (lambda * sd_x).powi(2));
        let inverse = slope(&pts, LineFitMethod::InverseOls);
        assert!(
            (inverse / theory - 1.0).abs() < 0.015,
            "inverse {inverse}, theory {theory}"
        );
    }

    /// Both axes noisy in proportion to their spread (the same reliability
    /// on each): the reduced major axis recovers the slope where OLS is
    /// attenuated and the inverse fit overshoots.
    #[test]
    fn reduced_major_axis_recovers_the_slope_under_proportional_noise() {
        let (lambda, sd_x, share) = (7.5, 0.6, 0.8);
        let pts = cloud(
            200_000,
            lambda,
            sd_x,
            share * sd_x,
            share * lambda * sd_x,
            13,
        );
        let rma = slope(&pts, LineFitMethod::ReducedMajorAxis);
        assert!((rma / lambda - 1.0).abs() < 0.01, "RMA {rma}");
        let reliability = 1.0 / (1.0 + share * share);
        let ols = slope(&pts, LineFitMethod::Ols);
        assert!(
            (ols / (lambda * reliability) - 1.0).abs() < 0.015,
            "OLS {ols}"
        );
        assert!(slope(&pts, LineFitMethod::InverseOls) > 1.4 * lambda);
    }

    /// Equal noise on both axes: the orthogonal fit recovers the slope.
    #[test]
    fn orthogonal_fit_recovers_the_slope_under_equal_noise() {
        let (lambda, sd_x, noise) = (1.8, 1.0, 0.5);
        let pts = cloud(200_000, lambda, sd_x, noise, noise, 14);
        let tls = slope(&pts, LineFitMethod::Orthogonal);
        assert!((tls / lambda - 1.0).abs() < 0.01, "TLS {tls}");
        assert!(slope(&pts, LineFitMethod::Ols) < 0.9 * lambda);
    }

    /// Swapping the axes inverts each symmetric method's slope (OLS and
    /// inverse OLS trade places); shuffling the points changes nothing.
    #[test]
    fn axis_swap_and_relabelling_invariances() {
        let pts = cloud(500, -2.2, 0.7, 0.3, 1.1, 15);
        let swapped: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (y, x)).collect();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-10 * a.abs().max(b.abs());
        assert!(close(
            slope(&swapped, LineFitMethod::Ols),
            1.0 / slope(&pts, LineFitMethod::InverseOls)
        ));
        assert!(close(
            slope(&swapped, LineFitMethod::ReducedMajorAxis),
            1.0 / slope(&pts, LineFitMethod::ReducedMajorAxis)
        ));
        assert!(close(
            slope(&swapped, LineFitMethod::Orthogonal),
            1.0 / slope(&pts, LineFitMethod::Orthogonal)
        ));
        let mut shuffled = pts.clone();
        shuffled.reverse();
        shuffled.rotate_left(123);
        for method in LineFitMethod::ALL {
            assert!(
                close(slope(&shuffled, method), slope(&pts, method)),
                "{method:?}"
            );
        }
    }

    /// The bootstrap interval of the reduced major axis covers the true
    /// slope about 95% of the time on clouds the size of the N = 6
    /// catalogue (68 points) with fig4's weak correlation.
    #[test]
    fn bootstrap_intervals_cover_the_truth_at_the_catalogue_size() {
        let (lambda, sd_x, share) = (7.5, 0.6, 1.4);
        let trials = 300;
        let mut covered = 0;
        let mut r_sum = 0.0;
        for t in 0..trials {
            let pts = cloud(
                68,
                lambda,
                sd_x,
                share * sd_x,
                share * lambda * sd_x,
                100 + t,
            );
            let fits = fit_lines(&pts, 500, t).unwrap();
            r_sum += fits.r;
            let [lo, hi] = fits
                .get(LineFitMethod::ReducedMajorAxis)
                .unwrap()
                .interval
                .unwrap();
            covered += usize::from(lo <= lambda && lambda <= hi);
        }
        let coverage = covered as f64 / trials as f64;
        let mean_r = r_sum / trials as f64;
        // r = 1 / (1 + share^2) = 0.34 here: weaker than fig4's 0.45.
        assert!(
            (mean_r - 1.0 / (1.0 + share * share)).abs() < 0.03,
            "mean r {mean_r}"
        );
        assert!((0.88..=0.99).contains(&coverage), "coverage {coverage}");
    }
}
