//! Figures of determinacy: the uncertain fraction against the perturbation
//! size with its power-law fit, and the measures of a damping sweep.

use std::path::Path;

use plotters::prelude::SeriesLabelPosition;

use super::kit::{
    BLUE, KEY_GREY, Mark, Panel, RED, Series, Split, draw_panel, render, render_pair,
};
use crate::error::BasinsError;
use crate::study::measures::UncertaintyReport;

/// Size of the uncertainty plot.
pub const UNCERTAINTY_SIZE: (u32, u32) = (720, 520);
/// Size of the sweep figure (two panels side by side).
pub const SWEEP_SIZE: (u32, u32) = (1280, 520);

fn fit_points(r: &UncertaintyReport) -> Vec<(f64, f64)> {
    let Some(f) = r.fit else { return Vec::new() };
    let (lo, hi) = r.points.iter().fold((f64::INFINITY, 0f64), |(a, b), p| {
        (a.min(p.eps), b.max(p.eps))
    });
    (0..=40)
        .map(|k| lo * (hi / lo).powf(k as f64 / 40.0))
        .map(|e| (e, 10f64.powf(f.intercept + f.alpha * e.log10())))
        .collect()
}

/// `f(eps)` on log-log axes, the fit dashed, the round-off floor as a
/// point at the floor's nudge size.
pub fn uncertainty(report: &UncertaintyReport, path: &Path) -> Result<(), BasinsError> {
    let mut panel = Panel::new(
        &format!("uncertain fraction f(eps): {}", report.title),
        "eps (free-disk perturbation, box units)",
        "f(eps)",
        true,
        true,
    );
    let points: Vec<(f64, f64)> = report
        .points
        .iter()
        .map(|p| (p.eps, p.uncertain.fraction))
        .collect();
    let mut measured = Series::new(
        Some(format!("{} directions per start", report.nudges)),
        BLUE,
        Mark::LineCircles,
        points,
    );
    // One standard error of a binomial share.
    measured.errors = report
        .points
        .iter()
        .map(|p| {
            let f = p.uncertain.fraction;
            (f * (1.0 - f) / p.uncertain.of.max(1) as f64).sqrt()
        })
        .collect();
    panel.series.push(measured);
    if let Some(f) = report.fit {
        panel.series.push(Series::new(
            Some(format!("fit: alpha = {:.3} +- {:.3}", f.alpha, f.alpha_se)),
            RED,
            Mark::Dashed,
            fit_points(report),
        ));
    }
    panel.note = Some(format!(
        "S_b = {:.3}, S_bb = {:.3}, boundary boxes {:.1}%",
        report.entropy.s_b,
        report.entropy.s_bb,
        100.0 * report.entropy.boundary_fraction
    ));
    panel.legend = Some(SeriesLabelPosition::LowerRight);
    panel.note_if_empty("no perturbation size left a start uncertain");
    render(path, UNCERTAINTY_SIZE, |root| draw_panel(root, &panel))
}

/// The measures of a damping sweep against `b_tilde`: (a) undetermined
/// fraction and boundary fraction, (b) `S_bb` and `alpha`.
pub fn determinacy_sweep(
    reports: &[(f64, UncertaintyReport)],
    path: &Path,
) -> Result<(), BasinsError> {
    if reports.is_empty() {
        return Err(BasinsError::Format("no reports: nothing to plot".into()));
    }
    let title = &reports[0].1.title;
    let mut left = Panel::new(
        &format!("(a) shares against damping: {title}"),
        "b_tilde (dimensionless damping)",
        "fraction of pixels",
        true,
        true,
    );
    left.series.push(Series::new(
        Some("undetermined (1e-15 nudges)".into()),
        RED,
        Mark::LineCircles,
        reports
            .iter()
            .filter_map(|(b, r)| r.undetermined.map(|u| (*b, u.fraction)))
            .collect(),
    ));
    left.series.push(Series::new(
        Some("boundary boxes".into()),
        BLUE,
        Mark::LineSquares,
        reports
            .iter()
            .map(|(b, r)| (*b, r.entropy.boundary_fraction))
            .collect(),
    ));
    left.legend = Some(SeriesLabelPosition::UpperRight);
    left.note_if_empty("no shares above zero");
    let mut right = Panel::new(
        "(b) S_bb and alpha against damping",
        "b_tilde (dimensionless damping)",
        "S_bb, alpha",
        true,
        false,
    );
    right.series.push(Series::new(
        Some("S_bb (boundary basin entropy)".into()),
        BLUE,
        Mark::LineSquares,
        reports.iter().map(|(b, r)| (*b, r.entropy.s_bb)).collect(),
    ));
    right.series.push(Series::new(
        Some("alpha (uncertainty exponent)".into()),
        RED,
        Mark::LineCircles,
        reports
            .iter()
            .filter_map(|(b, r)| r.fit.map(|f| (*b, f.alpha)))
            .collect(),
    ));
    right.series.push(Series::new(
        Some("ln 2 (fractal above, Daza et al.)".into()),
        KEY_GREY,
        Mark::Dashed,
        vec![
            (
                reports.iter().map(|r| r.0).fold(f64::INFINITY, f64::min),
                std::f64::consts::LN_2,
            ),
            (
                reports.iter().map(|r| r.0).fold(0.0, f64::max),
                std::f64::consts::LN_2,
            ),
        ],
    ));
    right.legend = Some(SeriesLabelPosition::UpperRight);
    render_pair(
        path,
        SWEEP_SIZE,
        Split::Left(SWEEP_SIZE.0 / 2),
        &left,
        &right,
    )
}
