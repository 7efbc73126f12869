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
    if let (Some(f), Some(u)) = (report.fit_above_floor, report.undetermined) {
        // f_0 + c eps^alpha: the floor plus the boundary's own law.
        let lo = report
            .points
            .iter()
            .map(|p| p.eps)
            .fold(f64::INFINITY, f64::min);
        let hi = report.points.iter().map(|p| p.eps).fold(0.0, f64::max);
        let curve = (0..=40)
            .map(|k| lo * (hi / lo).powf(k as f64 / 40.0))
            .map(|e| {
                (
                    e,
                    u.fraction + 10f64.powf(f.intercept + f.alpha * e.log10()),
                )
            })
            .collect();
        panel.series.push(Series::new(
            Some(format!(
                "floor {:.1}% + eps^alpha, alpha = {:.2}",
                100.0 * u.fraction,
                f.alpha
            )),
            KEY_GREY,
            Mark::Line,
            curve,
        ));
    }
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

/// The measures of a damping sweep against `b_tilde`: (a) the undetermined
/// share with its 95% interval, (b) the boundary fraction, `S_bb` and
/// `alpha`. Linear share axes, so that a share of 0 shows.
pub fn determinacy_sweep(
    title: &str,
    reports: &[(f64, UncertaintyReport)],
    path: &Path,
) -> Result<(), BasinsError> {
    if reports.is_empty() {
        return Err(BasinsError::Format("no reports: nothing to plot".into()));
    }
    // The scene's title goes into the right panel's title: the left one
    // is narrow and starts at the figure's edge.
    let mut left = Panel::new(
        "(a) undetermined pixels against damping",
        "b_tilde (dimensionless damping)",
        "undetermined share, % (1e-15 nudges)",
        true,
        false,
    );
    let judged: Vec<(f64, crate::study::determinacy::Share)> = reports
        .iter()
        .filter_map(|(b, r)| r.undetermined.map(|u| (*b, u)))
        .collect();
    let mut share = Series::new(
        Some("undetermined (bars: width of the 95% interval)".into()),
        RED,
        Mark::LineCircles,
        judged
            .iter()
            .map(|(b, u)| (*b, 100.0 * u.fraction))
            .collect(),
    );
    share.errors = judged
        .iter()
        .map(|(_, u)| 100.0 * (u.ci95[1] - u.ci95[0]) / 2.0)
        .collect();
    left.series.push(share);
    left.legend = Some(SeriesLabelPosition::UpperRight);
    left.note_if_empty("no map with nudges");
    let mut right = Panel::new(
        &format!("(b) boundaries: {title}"),
        "b_tilde (dimensionless damping)",
        "S_bb, alpha, boundary fraction",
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
        Some("boundary boxes (fraction)".into()),
        BLUE,
        Mark::LineCircles,
        reports
            .iter()
            .map(|(b, r)| (*b, r.entropy.boundary_fraction))
            .collect(),
    ));
    right.series.push(Series::new(
        Some("alpha (all sizes)".into()),
        RED,
        Mark::LineCircles,
        reports
            .iter()
            .filter_map(|(b, r)| r.fit.map(|f| (*b, f.alpha)))
            .collect(),
    ));
    right.series.push(Series::new(
        Some("alpha above the round-off floor".into()),
        KEY_GREY,
        Mark::Circles,
        reports
            .iter()
            .filter_map(|(b, r)| r.fit_above_floor.map(|f| (*b, f.alpha)))
            .collect(),
    ));
    let (lo, hi) = reports
        .iter()
        .fold((f64::INFINITY, 0f64), |(a, z), r| (a.min(r.0), z.max(r.0)));
    right.series.push(Series::new(
        Some("ln 2 (Daza et al.'s fractal criterion)".into()),
        KEY_GREY,
        Mark::Dashed,
        vec![(lo, std::f64::consts::LN_2), (hi, std::f64::consts::LN_2)],
    ));
    right.legend = Some(SeriesLabelPosition::LowerRight);
    render_pair(
        path,
        SWEEP_SIZE,
        Split::Left(SWEEP_SIZE.0 / 2),
        &left,
        &right,
    )
}
