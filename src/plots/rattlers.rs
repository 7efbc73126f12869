//! The paper's Fig. "floater": many runs of one packing drawn in its
//! reference frame, the backbone once (every run's backbone lies on it) and
//! every run's rattlers on top, so that the cavities a rattler can end up in
//! show as clouds.

use std::path::Path;

use plotters::prelude::*;

use super::kit::{FONT, drawing, probability, render};
use crate::error::BasinsError;
use crate::model::classify::diameters;
use crate::model::system::System;
use crate::study::rattlers::RattlerSnapshots;

/// Pixel size of [`rattler_positions`].
pub const RATTLERS_SIZE: (u32, u32) = (720, 800);

/// Draw `snapshots`: the unit box, the reference backbone to scale (grey),
/// the rattlers of all runs as a red density (how many runs' rattler disks,
/// to scale, cover a point; square-root shading) and each rattler's centre
/// as a dark dot.
/// `probability` is the packing's `P_n`, for the title. An error when no run
/// reached the packing.
pub fn rattler_positions(
    snapshots: &RattlerSnapshots,
    system: &System,
    probability_of_packing: f64,
    path: &Path,
) -> Result<(), BasinsError> {
    if snapshots.runs.is_empty() {
        return Err(BasinsError::Format(format!(
            "no run of the records reached packing {}: nothing to draw",
            snapshots.packing
        )));
    }
    if system.n() != snapshots.n {
        return Err(BasinsError::Format(format!(
            "the snapshots hold N = {}, the system N = {}",
            snapshots.n,
            system.n()
        )));
    }
    let rattlers_per_run = snapshots.runs[0].rattlers.len();
    let title = format!(
        "packing {} (P={}, N = {} {}): {} runs in its frame",
        snapshots.packing,
        probability(probability_of_packing),
        system.n(),
        system.sizes(),
        snapshots.runs.len()
    );
    let subtitle = format!(
        "backbone grey (every run's within {:.0e}); {} {} a run: red shade = share of runs covering, dots = centres",
        snapshots.max_backbone_offset.max(1e-16),
        rattlers_per_run,
        if rattlers_per_run == 1 {
            "rattler"
        } else {
            "rattlers"
        }
    );
    let grey = RGBColor(170, 175, 185);
    let ink = RGBColor(25, 25, 25);
    let centre = RGBColor(110, 10, 10);
    let side = RATTLERS_SIZE.0 as i32 - 60;
    let (x0, y0) = (30, 66);
    let at = |u: f64, v: f64| {
        (
            x0 + (u * side as f64).round() as i32,
            y0 + ((1.0 - v) * side as f64).round() as i32,
        )
    };
    // How many runs' rattlers cover each pixel: a density, where overlapping
    // translucent disks would band and saturate.
    let mut cover = vec![0u32; (side * side) as usize];
    for run in &snapshots.runs {
        let sigma = diameters(system, run.phi);
        for &i in &run.rattlers {
            let (cx, cy) = (run.positions[2 * i], run.positions[2 * i + 1]);
            let r = 0.5 * sigma[i];
            let lo = |c: f64| (((c - r) * side as f64).floor().max(0.0)) as i32;
            let hi = |c: f64| (((c + r) * side as f64).ceil().min(side as f64)) as i32;
            for py in lo(1.0 - cy)..hi(1.0 - cy) {
                for px in lo(cx)..hi(cx) {
                    let u = (px as f64 + 0.5) / side as f64 - cx;
                    let v = 1.0 - (py as f64 + 0.5) / side as f64 - cy;
                    if u * u + v * v <= r * r {
                        cover[(py * side + px) as usize] += 1;
                    }
                }
            }
        }
    }
    let most = cover.iter().copied().max().unwrap_or(0).max(1);
    render(path, RATTLERS_SIZE, |root| {
        root.draw(&Text::new(
            title.clone(),
            (14, 10),
            (FONT, 17).into_font().color(&ink),
        ))
        .map_err(drawing)?;
        root.draw(&Text::new(
            subtitle.clone(),
            (14, 34),
            (FONT, 14).into_font().color(&ink),
        ))
        .map_err(drawing)?;
        for py in 0..side {
            for px in 0..side {
                let c = cover[(py * side + px) as usize];
                if c == 0 {
                    continue;
                }
                // sqrt: a cavity visited by a few runs still shows.
                let t = (c as f64 / most as f64).sqrt();
                let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
                root.draw_pixel(
                    (x0 + px, y0 + py),
                    &RGBColor(mix(255.0, 200.0), mix(225.0, 30.0), mix(220.0, 30.0)),
                )
                .map_err(drawing)?;
            }
        }
        let reference_sigma = diameters(system, snapshots.phi_j);
        for &j in &snapshots.backbone {
            let c = at(snapshots.reference[2 * j], snapshots.reference[2 * j + 1]);
            let r = (0.5 * reference_sigma[j] * side as f64).round().max(1.0) as i32;
            root.draw(&Circle::new(c, r, ShapeStyle::from(&grey).filled()))
                .map_err(drawing)?;
            root.draw(&Circle::new(c, r, ShapeStyle::from(&ink).stroke_width(1)))
                .map_err(drawing)?;
        }
        for run in &snapshots.runs {
            for &i in &run.rattlers {
                let c = at(run.positions[2 * i], run.positions[2 * i + 1]);
                root.draw(&Circle::new(c, 2, ShapeStyle::from(&centre).filled()))
                    .map_err(drawing)?;
            }
        }
        root.draw(&Rectangle::new(
            [at(0.0, 1.0), at(1.0, 0.0)],
            ShapeStyle::from(&ink).stroke_width(2),
        ))
        .map_err(drawing)?;
        Ok(())
    })
}
