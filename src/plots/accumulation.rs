//! The accumulation curve of a census: distinct packings against MS
//! samples, the Michaelis-Menten curve fitted to it, and each richness
//! estimator as a level.

use std::path::Path;

use plotters::prelude::*;

use super::kit::{BLUE, KEY_GREY, Mark, Panel, RED, Series, draw_panel, rank_color, render};
use crate::error::BasinsError;
use crate::study::census::CensusReport;
use crate::study::estimators::Estimator;

/// Pixels of [`accumulation`].
pub const ACCUMULATION_SIZE: (u32, u32) = (1000, 700);

/// The census's accumulation curve with its Michaelis-Menten fit drawn on
/// to twice the samples, each estimator's value as a horizontal line, and
/// `reference` (a count and its label, e.g. the paper's) dashed. An error
/// for a report without a curve (written before reports had one).
pub fn accumulation(
    census: &CensusReport,
    reference: Option<(f64, &str)>,
    path: &Path,
) -> Result<(), BasinsError> {
    let curve = &census.accumulation;
    let Some(&(last, _)) = curve.last() else {
        return Err(BasinsError::invalid(
            "the census report has no accumulation curve (written by an older basins; run `basins merge` on its records for a new report)",
        ));
    };
    let mut panel = Panel::new(
        &format!(
            "distinct packings against MS samples, N = {} {}",
            census.n, census.sizes
        ),
        "MS samples",
        "distinct packings seen",
        false,
        false,
    );
    let span = |level: f64| vec![(0.0, level), (2.0 * last as f64, level)];
    if let Some(e) = &census.estimates {
        let shown: Vec<(Estimator, f64)> = e
            .values
            .iter()
            .copied()
            .filter(|(k, _)| !matches!(k, Estimator::Observed | Estimator::MichaelisMenten))
            .collect();
        for (k, (estimator, value)) in shown.iter().enumerate() {
            panel.series.push(Series::new(
                Some(format!("{}: {value:.0}", estimator.label())),
                rank_color(k + 2, 10),
                Mark::Line,
                span(*value),
            ));
        }
        if let Some(mm) = e.michaelis_menten {
            let fit = (0..=100)
                .map(|k| 2.0 * last as f64 * k as f64 / 100.0)
                .map(|m| (m, mm.at(m)))
                .collect();
            panel.series.push(Series::new(
                Some(format!("Michaelis-Menten fit, asymptote {:.0}", mm.s_max)),
                RED,
                Mark::Dashed,
                fit,
            ));
        }
    }
    if let Some((count, label)) = reference {
        panel.series.push(Series::new(
            Some(format!("{label}: {count:.0}")),
            KEY_GREY,
            Mark::Dashed,
            span(count),
        ));
    }
    let points = std::iter::once((0.0, 0.0))
        .chain(curve.iter().map(|&(m, s)| (m as f64, s as f64)))
        .collect();
    panel.series.push(Series::new(
        Some("seen".into()),
        BLUE,
        Mark::LineCircles,
        points,
    ));
    panel.legend = Some(SeriesLabelPosition::LowerRight);
    render(path, ACCUMULATION_SIZE, |root| draw_panel(root, &panel))
}
