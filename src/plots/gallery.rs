//! The gallery of a census's distinct packings, drawn to scale.

use std::path::Path;

use plotters::prelude::*;

use super::kit::{FONT, drawing, nonempty_census, probability, render};
use crate::error::BasinsError;
use crate::model::classify::{Catalogue, analyze, diameters};
use crate::model::contact::{Contact, Wall};
use crate::study::census::CensusReport;

/// Width of one gallery tile; a tile is this plus [`GALLERY_CAPTION`] high.
pub const GALLERY_TILE: u32 = 200;
/// Height of the caption under a gallery tile.
pub const GALLERY_CAPTION: u32 = 24;
/// Height of the gallery's title band.
pub const GALLERY_HEADER: u32 = 56;
/// Tiles per gallery row.
pub const GALLERY_COLUMNS: usize = 8;
/// At most this many packings are drawn in a gallery (the caption says so).
pub const GALLERY_MAX_TILES: usize = 100;

/// The gallery: the census's distinct packings in its order (most probable
/// first), [`GALLERY_COLUMNS`] tiles a row, at most [`GALLERY_MAX_TILES`]
/// (the title says when some are left out). Each tile is the unit box with
/// every disk of the packing's reference state to scale, backbone blue,
/// rattlers red, contacts as thin black lines between centres (and from a
/// centre to the wall it touches), captioned `P<id>  P=<P_n>  φ=<phi_J>`.
/// An error when the census is empty or names packings the catalogue lacks.
pub fn gallery(
    census: &CensusReport,
    catalogue: &Catalogue,
    path: &Path,
) -> Result<(), BasinsError> {
    nonempty_census(census)?;
    if catalogue.n != census.n {
        return Err(BasinsError::Format(format!(
            "the catalogue holds N = {} packings, the census N = {}",
            catalogue.n, census.n
        )));
    }
    let system = catalogue.system();
    let shown = &census.distinct_packings[..census.distinct_packings.len().min(GALLERY_MAX_TILES)];
    let mut tiles = Vec::with_capacity(shown.len());
    for p in shown {
        let packing = catalogue.packings.get(p.id).ok_or_else(|| {
            BasinsError::Format(format!(
                "census packing {} is not in the catalogue ({} packings)",
                p.id,
                catalogue.packings.len()
            ))
        })?;
        let phi = packing.phi_j;
        let x = &packing.reference;
        if x.len() != 2 * system.n()
            || !x.iter().all(|v| v.is_finite())
            || !(phi.is_finite() && phi > 0.0)
        {
            return Err(BasinsError::Format(format!(
                "catalogue packing {} has no valid reference state ({} coordinates, phi_J = {phi})",
                p.id,
                x.len()
            )));
        }
        let analysis = analyze(&system, x, phi);
        tiles.push((p, x, diameters(&system, phi), analysis));
    }
    let cols = tiles.len().min(GALLERY_COLUMNS);
    let rows = tiles.len().div_ceil(GALLERY_COLUMNS);
    let tile_h = GALLERY_TILE + GALLERY_CAPTION;
    let size = (
        cols as u32 * GALLERY_TILE + 20,
        rows as u32 * tile_h + GALLERY_HEADER + 10,
    );
    let count = census.distinct_packings.len();
    let noun = if count == 1 { "packing" } else { "packings" };
    let mut heading = format!(
        "{count} distinct MS {noun}, N = {} {}, {} samples, most probable first",
        census.n, census.sizes, census.samples
    );
    if census.distinct_packings.len() > shown.len() {
        heading = format!("{heading}; the first {} shown", shown.len());
    }
    let blue = RGBColor(90, 130, 215);
    let red = RGBColor(220, 80, 70);
    let ink = RGBColor(25, 25, 25);
    render(path, size, |root| {
        // Narrow galleries get two heading lines so that the text fits.
        let lines: Vec<String> = if cols >= 5 {
            vec![
                heading.clone(),
                "backbone blue, rattlers red, contacts black".into(),
            ]
        } else {
            vec![
                format!("{count} MS {noun}, N = {} {}", census.n, census.sizes),
                "blue backbone, red rattlers".into(),
            ]
        };
        for (k, line) in lines.iter().enumerate() {
            root.draw(&Text::new(
                line.clone(),
                (10, 8 + 22 * k as i32),
                (FONT, if k == 0 { 18 } else { 15 }).into_font().color(&ink),
            ))
            .map_err(drawing)?;
        }
        for (k, (p, x, sigma, analysis)) in tiles.iter().enumerate() {
            let (col, row) = ((k % GALLERY_COLUMNS) as i32, (k / GALLERY_COLUMNS) as i32);
            let pad = 14;
            let side = GALLERY_TILE as i32 - 2 * pad;
            let x0 = 10 + col * GALLERY_TILE as i32 + pad;
            let y0 = GALLERY_HEADER as i32 + row * tile_h as i32 + 4;
            // Unit box, y up.
            let at = |u: f64, v: f64| {
                (
                    x0 + (u * side as f64).round() as i32,
                    y0 + ((1.0 - v) * side as f64).round() as i32,
                )
            };
            for i in 0..system.n() {
                let (cx, cy) = (x[2 * i], x[2 * i + 1]);
                let r = (0.5 * sigma[i] * side as f64).round().max(1.0) as i32;
                let fill = if analysis.rattler[i] { red } else { blue };
                root.draw(&Circle::new(
                    at(cx, cy),
                    r,
                    ShapeStyle::from(&fill).filled(),
                ))
                .map_err(drawing)?;
                root.draw(&Circle::new(
                    at(cx, cy),
                    r,
                    ShapeStyle::from(&ink).stroke_width(1),
                ))
                .map_err(drawing)?;
            }
            for c in &analysis.contacts {
                let (a, b) = match *c {
                    Contact::Pair { i, j } => {
                        (at(x[2 * i], x[2 * i + 1]), at(x[2 * j], x[2 * j + 1]))
                    }
                    Contact::Wall { i, wall } => {
                        let (u, v) = (x[2 * i], x[2 * i + 1]);
                        let touch = match wall {
                            Wall::Left => (0.0, v),
                            Wall::Right => (1.0, v),
                            Wall::Bottom => (u, 0.0),
                            Wall::Top => (u, 1.0),
                        };
                        (at(u, v), at(touch.0, touch.1))
                    }
                };
                root.draw(&PathElement::new(
                    vec![a, b],
                    ShapeStyle::from(&ink).stroke_width(1),
                ))
                .map_err(drawing)?;
            }
            root.draw(&Rectangle::new(
                [at(0.0, 1.0), at(1.0, 0.0)],
                ShapeStyle::from(&ink).stroke_width(2),
            ))
            .map_err(drawing)?;
            let caption = format!("P{}  P={}  φ={:.4}", p.id, probability(p.fraction), p.phi_j);
            let style = TextStyle::from((FONT, 14).into_font()).color(&ink).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                ),
            );
            root.draw(&Text::new(caption, (x0 + side / 2, y0 + side + 5), style))
                .map_err(drawing)?;
        }
        Ok(())
    })
}
