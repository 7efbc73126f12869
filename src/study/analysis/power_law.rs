//! Power laws `y = a x^b` fitted on log-log axes, with confidence
//! intervals: how a measure scales with N.

use serde::{Deserialize, Serialize};

use super::statistics::student_t_975;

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
