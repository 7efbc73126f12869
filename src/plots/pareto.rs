//! The Pareto plot of an accuracy table: error against wall time per setting.

use std::path::Path;

use plotters::prelude::*;

use super::kit::{BLUE, FONT, Mark, Panel, RED, Series, draw_panel, drawing, render};
use crate::error::BasinsError;
use crate::model::Precision;
use crate::study::accuracy::{AccuracyReport, Row};

/// Pixels of the Pareto plot: three panels side by side under a header line.
pub const PARETO_SIZE: (u32, u32) = (1950, 600);

/// Settings whose points fall together (within `0.08` decades on both log
/// axes) share one tag, their names joined and wrapped, so that coinciding
/// presets stay readable: `(x, y, lines)` per group, at the group's first point.
fn merged_tags(points: &[(f64, f64, String)]) -> Vec<(f64, f64, String)> {
    let mut groups: Vec<(f64, f64, Vec<String>)> = vec![];
    for (x, y, name) in points {
        let near = |g: &(f64, f64, Vec<String>)| {
            (g.0.log10() - x.log10()).abs() < 0.08 && (g.1.log10() - y.log10()).abs() < 0.08
        };
        match groups.iter_mut().find(|g| near(g)) {
            Some(g) => g.2.push(name.clone()),
            None => groups.push((*x, *y, vec![name.clone()])),
        }
    }
    groups
        .into_iter()
        .map(|(x, y, names)| {
            // Lines of at most ~24 characters: a tag must not cross a panel.
            let mut lines: Vec<String> = vec![];
            for name in names {
                match lines.last_mut() {
                    Some(l) if l.len() + name.len() < 24 => {
                        l.push_str(", ");
                        l.push_str(&name);
                    }
                    _ => lines.push(name),
                }
            }
            (x, y, lines.join("\n"))
        })
        .collect()
}

/// The Pareto plot of an accuracy table, each panel against the wall time of
/// the batch, log-log, one point per setting (red: f32, on its own engine;
/// black: the reference): (a) the fraction of starts whose final state
/// differs from the reference's, (b) the largest `|phi_J - phi_J_ref|` over
/// the starts that agree, (c) the unstable (saddle) fraction. A zero cannot
/// sit on a log axis: fractions of zero are drawn on the dashed line at
/// `1 / (2 starts)`, a `phi_J` error of zero on the one at 1e-16 (below f64
/// resolution of `phi_J ~ 0.6`). [`PARETO_SIZE`] pixels.
pub fn pareto(report: &AccuracyReport, path: &Path) -> Result<(), BasinsError> {
    let rows: Vec<_> = report.all_rows().collect();
    if rows.is_empty() {
        return Err(BasinsError::invalid("the accuracy table has no rows"));
    }
    let fraction_floor = 0.5 / report.starts.count.max(1) as f64;
    let xs: Vec<f64> = rows
        .iter()
        .map(|r| r.wall_s)
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    if xs.is_empty() {
        return Err(BasinsError::invalid(
            "the accuracy table has no row with a wall time",
        ));
    }
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(0.0, f64::max);
    let panel = |title: &str,
                 y_desc: &str,
                 value: &dyn Fn(&Row) -> f64,
                 floor: f64,
                 ceiling: Option<f64>| {
        let mut p = Panel::new(title, "wall time of the batch (s)", y_desc, true, true);
        let mut points = vec![];
        for (k, r) in rows.iter().enumerate() {
            let v = value(r);
            if !r.wall_s.is_finite() || r.wall_s <= 0.0 || v.is_nan() {
                continue;
            }
            let y = v.max(floor);
            let color = if r.precision == Precision::F32 {
                RED
            } else if k == 0 {
                RGBColor(0, 0, 0)
            } else {
                BLUE
            };
            p.series
                .push(Series::new(None, color, Mark::Circles, vec![(r.wall_s, y)]));
            points.push((r.wall_s, y, r.name.clone()));
        }
        p.tags = merged_tags(&points);
        p.series.push(Series::new(
            None,
            RGBColor(127, 127, 127),
            Mark::Dashed,
            vec![(lo, floor), (hi, floor)],
        ));
        if let Some(top) = ceiling {
            // Fractions span "none" to "all", so the panels compare by eye.
            p.series.push(Series::new(
                None,
                RGBColor(200, 200, 200),
                Mark::Dashed,
                vec![(lo, top), (hi, top)],
            ));
        }
        p
    };
    let panels = [
        panel(
            "(a) starts ending elsewhere than the reference",
            "fraction of starts that differ",
            &|r| r.differ,
            fraction_floor,
            Some(1.0),
        ),
        panel(
            "(b) phi_J error where the packing agrees",
            "max |phi_J - phi_J ref|",
            &|r| r.phi_j_err_max,
            1e-16,
            None,
        ),
        panel(
            "(c) starts ending on a saddle (unstable)",
            "unstable fraction",
            &|r| r.unstable,
            fraction_floor,
            Some(1.0),
        ),
    ];
    let header = format!(
        "{}: {} starts ({}); f64 rows on {}{}; dashed: none / all, exact phi_J",
        report.title,
        report.starts.count,
        report.starts.kind,
        report.engine,
        report
            .f32_engine
            .as_ref()
            .map(|e| format!(", f32 (red) on {e}"))
            .unwrap_or_default()
    );
    render(path, PARETO_SIZE, |root| {
        let (top, rest) = root.split_vertically(34);
        top.draw(&Text::new(
            header,
            (14, 10),
            (FONT, 16).into_font().color(&RGBColor(60, 60, 60)),
        ))
        .map_err(drawing)?;
        let w = PARETO_SIZE.0 / 3;
        let (a, bc) = rest.split_horizontally(w);
        let (b, c) = bc.split_horizontally(w);
        draw_panel(&a, &panels[0])?;
        draw_panel(&b, &panels[1])?;
        draw_panel(&c, &panels[2])
    })
}
