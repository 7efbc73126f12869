//! Pictures of a continuation ([`crate::study::continuation`]): the basin
//! fractions stacked against the varied field, tipping matrices as heatmaps
//! with a thumbnail of every state on both axes, and the movie: one map
//! figure per value with the value and its fractions on it, as an animated
//! PNG or GIF. Drawn with the map figure's raster and embedded font, so the
//! pictures are the same bytes natively and in a browser.

use image::RgbaImage;

use super::figure::raster::Canvas;
use super::figure::text::{self, Across, Down};
use super::figure::{Thumbnail, map_figure};
use crate::error::BasinsError;
use crate::model::classify::Catalogue;
use crate::paint::{PixelPainter, packing_color, special_colors};
use crate::study::continuation::fractions::{Band, Fractions};
use crate::study::continuation::tipping::Tipping;
use crate::study::continuation::{Class, Level, MapSeries};

const TITLE: f64 = 17.0;
const TEXT: f64 = 14.0;
const SMALL: f64 = 12.0;
const MARGIN: i32 = 14;
const INK: [u8; 3] = [25, 25, 25];
const GRID: [u8; 3] = [205, 205, 205];
const UNDETERMINED: [u8; 3] = [70, 70, 70];
/// Most states a tipping heatmap draws (the CSV and JSON keep all).
const TIPPING_MAX_SHOWN: usize = 64;
/// Most bands named in a legend; the rest are summed into one line.
const LEGEND_ROWS: usize = 24;

/// How a series' pictures colour its states: the series' catalogue, and
/// whether the maps darken packings with rattlers (the scene's
/// `mark_rattlers`), so that a band has its pixels' colour.
#[derive(Clone, Copy)]
pub struct Colors<'a> {
    pub catalogue: &'a Catalogue,
    pub darken_rattlers: bool,
}

/// The colour of a band: a state in its map colour (microstates) or its
/// packing colour (packings), the special entries as the map paints them.
pub fn band_color(band: Band, level: Level, colors: Colors<'_>) -> [u8; 3] {
    let catalogue = colors.catalogue;
    let [not_run, failed, unstable] = special_colors();
    let rgba = match band {
        Band::Class(Class::State(id)) => match level {
            Level::Microstate if id < catalogue.microstates.len() => {
                super::legend::microstate_color(catalogue, id, colors.darken_rattlers)
            }
            _ => packing_color(id),
        },
        Band::Class(Class::Unstable) => unstable,
        Band::Class(Class::Failed) => failed,
        Band::Undetermined => [UNDETERMINED[0], UNDETERMINED[1], UNDETERMINED[2], 255],
        Band::NotRun => not_run,
    };
    [rgba[0], rgba[1], rgba[2]]
}

struct Raster {
    rgb: Vec<u8>,
    width: u32,
    height: u32,
}

impl Raster {
    fn new(width: u32, height: u32) -> Raster {
        Raster {
            rgb: vec![255; (width * height * 3) as usize],
            width,
            height,
        }
    }

    fn canvas(&mut self) -> Canvas<'_> {
        Canvas {
            rgb: &mut self.rgb,
            width: self.width,
            height: self.height,
        }
    }

    fn text(
        &mut self,
        s: &str,
        at: (i32, i32),
        size: f64,
        anchor: (Across, Down),
    ) -> Result<(), BasinsError> {
        text::draw(&mut self.canvas(), s, at, size, anchor, INK)
    }

    fn rect(&mut self, x: i32, y: i32, w: i32, h: i32, color: [u8; 3]) {
        self.canvas()
            .fill_rect(x as i64, y as i64, w as i64, h as i64, color);
    }

    fn outline(&mut self, x: i32, y: i32, w: i32, h: i32, width: i32, color: [u8; 3]) {
        self.rect(x, y, w, width, color);
        self.rect(x, y + h - width, w, width, color);
        self.rect(x, y, width, h, color);
        self.rect(x + w - width, y, width, h, color);
    }

    /// Diagonal hatch over a rectangle: the map's mark for undetermined.
    fn hatch(&mut self, x: i32, y: i32, w: i32, h: i32) {
        for py in y..y + h {
            for px in x..x + w {
                if (px + py).rem_euclid(6) == 0 {
                    self.canvas()
                        .blend(px as i64, py as i64, [255, 255, 255], 0.8);
                }
            }
        }
    }

    fn into_image(self) -> RgbaImage {
        let rgba = self
            .rgb
            .chunks(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect();
        RgbaImage::from_raw(self.width, self.height, rgba).expect("buffer of the image's size")
    }
}

/// `text` broken at spaces into lines at most `width` pixels wide.
fn wrap(text: &str, size: f64, width: i32) -> Result<Vec<String>, BasinsError> {
    let mut lines: Vec<String> = Vec::new();
    let mut current = String::new();
    for word in text.split(' ') {
        let trial = if current.is_empty() {
            word.to_string()
        } else {
            format!("{current} {word}")
        };
        if !current.is_empty() && text::width(&trial, size)? > width {
            lines.push(std::mem::replace(&mut current, word.to_string()));
        } else {
            current = trial;
        }
    }
    lines.push(current);
    Ok(lines)
}

/// A band's name in a legend: a microstate as the map's legend names it
/// (`#7 P0 pol 2 perm 4`), the rest by [`Band::name`].
fn band_label(band: Band, level: Level, catalogue: &Catalogue) -> String {
    match (band, level) {
        (Band::Class(Class::State(id)), Level::Microstate) if id < catalogue.microstates.len() => {
            format!("#{id} {}", super::legend::microstate_name(catalogue, id))
        }
        _ => band.name(level),
    }
}

fn line(size: f64) -> i32 {
    (size * 1.35).ceil() as i32
}

/// The bands a legend names: the largest `LEGEND_ROWS` by their largest
/// fraction anywhere, in stacking order, and how many were left out.
fn legend_bands(f: &Fractions) -> (Vec<usize>, usize) {
    let mut by_size: Vec<usize> = (0..f.bands.len()).collect();
    let peak = |b: usize| {
        f.shares
            .iter()
            .map(|s| s[b].fraction)
            .fold(0.0f64, f64::max)
    };
    by_size.sort_by(|&a, &b| peak(b).total_cmp(&peak(a)).then(a.cmp(&b)));
    let left_out = by_size.len().saturating_sub(LEGEND_ROWS);
    by_size.truncate(LEGEND_ROWS);
    by_size.sort_unstable();
    (by_size, left_out)
}

/// The stacked basin fractions: a bar per value (in the series' order), a
/// band per state bottom to top in its map colour, then unstable, failed
/// and the undetermined (hatched) on top; a census's 95% intervals as
/// whiskers at each band's top; a state's bar outlined where it
/// (re)appears, and the count of states appearing (+) and vanishing (-)
/// under every bar.
pub fn fractions_figure(
    f: &Fractions,
    colors: Colors<'_>,
    subtitle: &str,
) -> Result<RgbaImage, BasinsError> {
    let catalogue = colors.catalogue;
    let values = f.values.len().max(1) as i32;
    let slot = (560 / values).clamp(34, 90);
    let plot_w = slot * values;
    let plot_h = 380;
    let (legend, left_out) = legend_bands(f);
    let legend_w = 290;
    let axis_w = text::width("0.75", SMALL)? + 10;
    let left = MARGIN + line(TEXT) + axis_w;
    let width = (left + plot_w + 2 * MARGIN + legend_w) as u32;
    let subtitle = wrap(subtitle, SMALL, width as i32 - 2 * MARGIN)?;
    let top = MARGIN + line(TITLE) + (subtitle.len() as i32 + 1) * line(SMALL) + 8;
    let legend_h = (legend.len() as i32 + 3) * (line(SMALL) + 2) + MARGIN;
    let height = (top + plot_h + 3 * line(SMALL) + line(TEXT) + MARGIN).max(top + legend_h) as u32;
    let mut r = Raster::new(width, height);
    r.text(
        &format!("basin fractions against {}", f.field),
        (MARGIN, MARGIN),
        TITLE,
        (Across::Left, Down::Top),
    )?;
    for (k, l) in subtitle.iter().enumerate() {
        r.text(
            l,
            (MARGIN, MARGIN + line(TITLE) + k as i32 * line(SMALL)),
            SMALL,
            (Across::Left, Down::Top),
        )?;
    }
    let y_of = |v: f64| top + plot_h - (v * plot_h as f64).round() as i32;
    for k in 0..=4 {
        let v = k as f64 / 4.0;
        r.rect(left, y_of(v), plot_w, 1, GRID);
        r.text(
            &format!("{v}"),
            (left - 6, y_of(v)),
            SMALL,
            (Across::Right, Down::Center),
        )?;
    }
    let bar_w = (slot * 3 / 5).max(12);
    let appear_at = |at: usize, b: usize| {
        f.appears
            .iter()
            .any(|c| c.at == at && Band::Class(c.class) == f.bands[b])
    };
    for (k, shares) in f.shares.iter().enumerate() {
        let x = left + k as i32 * slot + (slot - bar_w) / 2;
        let mut below = 0.0;
        let mut whiskers = Vec::new();
        for (b, share) in shares.iter().enumerate() {
            if share.count == 0 {
                continue;
            }
            let (y0, y1) = (y_of(below + share.fraction), y_of(below));
            let color = band_color(share.band, f.level, colors);
            r.rect(x, y0, bar_w, (y1 - y0).max(1), color);
            if share.band == Band::Undetermined {
                r.hatch(x, y0, bar_w, y1 - y0);
            }
            if appear_at(k, b) {
                r.outline(x, y0, bar_w, (y1 - y0).max(2), 2, INK);
            }
            if let Some([lo, hi]) = share.ci {
                whiskers.push((below + lo, below + hi));
            }
            below += share.fraction;
        }
        for (lo, hi) in whiskers {
            let (ya, yb) = (y_of(hi), y_of(lo));
            r.rect(x + bar_w - 3, ya, 1, (yb - ya).max(1), INK);
            r.rect(x + bar_w - 5, ya, 5, 1, INK);
            r.rect(x + bar_w - 5, yb, 5, 1, INK);
        }
        let cx = left + k as i32 * slot + slot / 2;
        r.text(
            &f.values[k],
            (cx, top + plot_h + 4),
            SMALL,
            (Across::Center, Down::Top),
        )?;
        let plus = f.appears.iter().filter(|c| c.at == k).count();
        let minus = f.vanishes.iter().filter(|c| c.at == k).count();
        if plus + minus > 0 {
            r.text(
                &format!("+{plus} -{minus}"),
                (cx, top + plot_h + 4 + line(SMALL)),
                SMALL,
                (Across::Center, Down::Top),
            )?;
        }
    }
    r.rect(left, top, 1, plot_h + 1, INK);
    r.rect(left, top + plot_h, plot_w, 1, INK);
    r.text(
        &f.field,
        (left + plot_w / 2, top + plot_h + 4 + 2 * line(SMALL)),
        TEXT,
        (Across::Center, Down::Top),
    )?;
    r.text(
        &format!(
            "fraction of the {} {}",
            f.starts,
            if f.level == Level::Microstate {
                "pixels"
            } else {
                "starts"
            }
        ),
        (MARGIN, top - line(SMALL) - 4),
        SMALL,
        (Across::Left, Down::Top),
    )?;
    // Legend: top band first, as the bars read.
    let lx = left + plot_w + 2 * MARGIN;
    let mut ly = top;
    for &b in legend.iter().rev() {
        let band = f.bands[b];
        r.rect(lx, ly + 2, 14, 14, band_color(band, f.level, colors));
        if band == Band::Undetermined {
            r.hatch(lx, ly + 2, 14, 14);
        }
        r.outline(lx, ly + 2, 14, 14, 1, INK);
        let peak = f.shares.iter().map(|s| s[b].fraction).fold(0.0, f64::max);
        r.text(
            &format!(
                "{} (up to {:.1}%)",
                band_label(band, f.level, catalogue),
                100.0 * peak
            ),
            (lx + 20, ly + 9),
            SMALL,
            (Across::Left, Down::Center),
        )?;
        ly += line(SMALL) + 2;
    }
    if left_out > 0 {
        r.text(
            &format!("and {left_out} smaller bands"),
            (lx, ly + 4),
            SMALL,
            (Across::Left, Down::Top),
        )?;
        ly += line(SMALL);
    }
    r.text(
        "outlined: a state (re)appearing",
        (lx, ly + 10),
        SMALL,
        (Across::Left, Down::Top),
    )?;
    Ok(r.into_image())
}

/// A thumbnail of a state of the catalogue: the microstate's polarization
/// image (or the packing's reference state); `None` for unstable and failed.
fn state_thumbnail(class: Class, level: Level, catalogue: &Catalogue) -> Option<Thumbnail> {
    let Class::State(id) = class else {
        return None;
    };
    let system = catalogue.system();
    match level {
        Level::Microstate => {
            let m = catalogue.microstates.get(id)?;
            let p = &catalogue.packings[m.packing];
            Some(Thumbnail::of_state(
                &system,
                &p.polarizations[m.polarization].image,
                p.phi_j,
            ))
        }
        Level::Packing => {
            let p = catalogue.packings.get(id)?;
            Some(Thumbnail::of_state(&system, &p.reference, p.phi_j))
        }
    }
}

/// A tipping matrix as a heatmap: rows the states at the first value,
/// columns at the second, each cell shaded by the row's fraction (white 0,
/// dark blue 1, grey rows for a state not met at the first value), a
/// thumbnail and the map colour of every state on both axes.
pub fn tipping_figure(t: &Tipping, colors: Colors<'_>) -> Result<RgbaImage, BasinsError> {
    let catalogue = colors.catalogue;
    // A census at large N meets thousands of packings: the heatmap shows
    // the states with the most starts at either value (the CSV and JSON
    // keep every one), so that the picture stays readable and its size bounded.
    let shown: Vec<usize> = {
        let mut by_starts: Vec<usize> = (0..t.classes.len()).collect();
        let starts =
            |i: usize| t.row_total(i) + (0..t.classes.len()).map(|r| t.counts[r][i]).sum::<usize>();
        by_starts.sort_by(|&a, &b| starts(b).cmp(&starts(a)).then(a.cmp(&b)));
        by_starts.truncate(TIPPING_MAX_SHOWN);
        by_starts.sort_unstable();
        by_starts
    };
    let n = shown.len() as i32;
    let cell = (640 / n.max(1)).clamp(10, 44);
    let thumb = cell.min(40);
    let with_text = cell >= 30;
    let label_w = text::width("unstable", SMALL)?;
    let axis = thumb + 18 + label_w + 6;
    let column_axis = thumb + 3 + 10 + 4 + line(SMALL) + 4;
    let left = MARGIN + axis;
    let top = MARGIN + line(TITLE) + 2 * line(SMALL) + 8 + column_axis;
    let side = cell * n;
    let width = (left + side + MARGIN).max(560) as u32;
    let height = (top + side + MARGIN + line(SMALL)) as u32;
    let mut r = Raster::new(width, height);
    r.text(
        &format!("tipping {} {} -> {}", t.field, t.from_value, t.to_value),
        (MARGIN, MARGIN),
        TITLE,
        (Across::Left, Down::Top),
    )?;
    r.text(
        &t.describe(),
        (MARGIN, MARGIN + line(TITLE)),
        SMALL,
        (Across::Left, Down::Top),
    )?;
    r.text(
        &format!(
            "rows: {} at {}; columns: at {}; each row sums to 1{}",
            t.level.name(),
            t.from_value,
            t.to_value,
            if shown.len() < t.classes.len() {
                format!(
                    " (the {} states with most starts of {}; the CSV has all)",
                    shown.len(),
                    t.classes.len()
                )
            } else {
                String::new()
            }
        ),
        (MARGIN, MARGIN + line(TITLE) + line(SMALL)),
        SMALL,
        (Across::Left, Down::Top),
    )?;
    let axis_state = |r: &mut Raster, class: Class, x: i32, y: i32| -> Result<(), BasinsError> {
        let color = band_color(Band::Class(class), t.level, colors);
        match state_thumbnail(class, t.level, catalogue) {
            Some(th) => th.draw(&mut r.canvas(), x as i64, y as i64, thumb as u32),
            None => {
                r.rect(x, y, thumb, thumb, color);
                let letter = if class == Class::Unstable { "U" } else { "F" };
                r.text(
                    letter,
                    (x + thumb / 2, y + thumb / 2),
                    SMALL,
                    (Across::Center, Down::Center),
                )?;
            }
        }
        r.outline(x, y, thumb, thumb, 1, INK);
        Ok(())
    };
    for (i, class) in shown.iter().map(|&k| t.classes[k]).enumerate() {
        let at = i as i32 * cell;
        // Row axis: thumbnail, swatch, name.
        let y = top + at + (cell - thumb) / 2;
        axis_state(&mut r, class, MARGIN, y)?;
        let color = band_color(Band::Class(class), t.level, colors);
        r.rect(MARGIN + thumb + 3, top + at + 1, 10, cell - 2, color);
        if cell >= 14 {
            r.text(
                &short_name(class),
                (left - 4, top + at + cell / 2),
                SMALL,
                (Across::Right, Down::Center),
            )?;
        }
        // Column axis.
        let x = left + at + (cell - thumb) / 2;
        axis_state(&mut r, class, x, top - column_axis)?;
        r.rect(
            left + at + 1,
            top - column_axis + thumb + 3,
            cell - 2,
            10,
            color,
        );
        if cell >= 14 {
            r.text(
                &short_name(class),
                (left + at + cell / 2, top - 4 - line(SMALL)),
                SMALL,
                (Across::Center, Down::Top),
            )?;
        }
    }
    for (row, &i) in shown.iter().enumerate() {
        for (column, &j) in shown.iter().enumerate() {
            let (x, y) = (left + column as i32 * cell, top + row as i32 * cell);
            let color = match t.fraction(i, j) {
                None => [225, 225, 225],
                Some(v) => shade(v),
            };
            r.rect(x, y, cell, cell, color);
            if let (true, Some(v)) = (with_text, t.fraction(i, j))
                && t.counts[i][j] > 0
            {
                let label = if v >= 0.995 {
                    "1".to_string()
                } else if v < 0.005 {
                    "<.01".to_string()
                } else {
                    format!("{:.2}", v).trim_start_matches('0').to_string()
                };
                let ink = if v > 0.55 { [255, 255, 255] } else { INK };
                text::draw(
                    &mut r.canvas(),
                    &label,
                    (x + cell / 2, y + cell / 2),
                    SMALL,
                    (Across::Center, Down::Center),
                    ink,
                )?;
            }
        }
    }
    for k in 0..=n {
        r.rect(left + k * cell, top, 1, side, GRID);
        r.rect(left, top + k * cell, side, 1, GRID);
    }
    r.outline(left, top, side + 1, side + 1, 1, INK);
    Ok(r.into_image())
}

fn short_name(class: Class) -> String {
    match class {
        Class::State(id) => format!("{id}"),
        Class::Unstable => "unst.".into(),
        Class::Failed => "fail".into(),
    }
}

/// White at 0 to dark blue at 1, with a visible step above 0.
fn shade(v: f64) -> [u8; 3] {
    if v <= 0.0 {
        return [255, 255, 255];
    }
    let t = 0.12 + 0.88 * v.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    [lerp(255.0, 20.0), lerp(255.0, 50.0), lerp(255.0, 140.0)]
}

/// One frame of the movie per value, in the series' order: the map figure
/// (painted by `painter`, colours of the series' one catalogue) under a
/// header with the field's value, its place in the series and a bar of its
/// fractions. Every frame has the size of the largest.
pub fn movie_frames(
    series: &MapSeries,
    fractions: &Fractions,
    painter: &dyn PixelPainter,
    scale: Option<u32>,
) -> Result<Vec<RgbaImage>, BasinsError> {
    let figures = series
        .maps
        .iter()
        .map(|m| map_figure(m, painter, scale, m.precision))
        .collect::<Result<Vec<_>, _>>()?;
    let colors = Colors {
        catalogue: &series.catalogue,
        darken_rattlers: series
            .maps
            .first()
            .is_some_and(|m| m.scene.view.mark_rattlers),
    };
    let width = figures
        .iter()
        .map(|f| f.width())
        .max()
        .unwrap_or(1)
        .max(480);
    let header = (MARGIN + line(TITLE) + 20 + line(SMALL) + MARGIN) as u32;
    let height = figures.iter().map(|f| f.height()).max().unwrap_or(1) + header;
    figures
        .iter()
        .enumerate()
        .map(|(k, fig)| {
            let mut r = Raster::new(width, height);
            r.text(
                &format!(
                    "{}   ({} of {})",
                    series.vary.label(k),
                    k + 1,
                    series.maps.len()
                ),
                (MARGIN, MARGIN),
                TITLE,
                (Across::Left, Down::Top),
            )?;
            let (bx, by) = (MARGIN, MARGIN + line(TITLE) + 2);
            let bw = width as i32 - 2 * MARGIN;
            let mut x = 0.0f64;
            for share in &fractions.shares[k] {
                let w = share.fraction * bw as f64;
                let (x0, x1) = (bx + x.round() as i32, bx + (x + w).round() as i32);
                let color = band_color(share.band, fractions.level, colors);
                r.rect(x0, by, x1 - x0, 18, color);
                if share.band == Band::Undetermined {
                    r.hatch(x0, by, x1 - x0, 18);
                }
                x += w;
            }
            r.outline(bx, by, bw, 18, 1, INK);
            let kept = fractions.shares[k]
                .iter()
                .filter(|s| matches!(s.band, Band::Class(Class::State(_))) && s.count > 0)
                .count();
            r.text(
                &format!(
                    "fractions of the {} pixels: {kept} {}s{}",
                    fractions.starts,
                    fractions.level.name(),
                    match fractions
                        .bands
                        .iter()
                        .position(|b| *b == Band::Undetermined)
                    {
                        Some(b) => format!(
                            ", {:.1}% undetermined (hatched)",
                            100.0 * fractions.shares[k][b].fraction
                        ),
                        None => String::new(),
                    }
                ),
                (bx, by + 22),
                SMALL,
                (Across::Left, Down::Top),
            )?;
            let mut image = r.into_image();
            image::imageops::overlay(&mut image, fig, 0, header as i64);
            Ok(image)
        })
        .collect()
}

/// What a movie file is written as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MovieFormat {
    /// Animated PNG: lossless, every frame exact.
    Apng,
    /// GIF: 256 colours a frame, for tools that play no APNG.
    Gif,
}

impl MovieFormat {
    /// From a file name: `.apng` or `.png` is an animated PNG, `.gif` a GIF.
    pub fn of_path(path: &std::path::Path) -> Result<MovieFormat, BasinsError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("apng" | "png") => Ok(MovieFormat::Apng),
            Some("gif") => Ok(MovieFormat::Gif),
            _ => Err(BasinsError::invalid(format!(
                "--movie {}: name it .apng (or .png) for an animated PNG, .gif for a GIF",
                path.display()
            ))),
        }
    }
}

/// Encode frames of one size, each shown `delay_ms`, looping forever.
pub fn encode_movie(
    frames: &[RgbaImage],
    delay_ms: u16,
    format: MovieFormat,
) -> Result<Vec<u8>, BasinsError> {
    let Some(first) = frames.first() else {
        return Err(BasinsError::invalid("a movie needs at least one frame"));
    };
    let (w, h) = first.dimensions();
    if frames.iter().any(|f| f.dimensions() != (w, h)) {
        return Err(BasinsError::invalid("every frame of a movie has one size"));
    }
    let fail = |e: &dyn std::fmt::Display| BasinsError::Format(format!("encoding the movie: {e}"));
    let mut out = Vec::new();
    match format {
        MovieFormat::Apng => {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_animated(frames.len() as u32, 0)
                .map_err(|e| fail(&e))?;
            enc.set_frame_delay(delay_ms, 1000).map_err(|e| fail(&e))?;
            let mut writer = enc.write_header().map_err(|e| fail(&e))?;
            for f in frames {
                writer.write_image_data(f.as_raw()).map_err(|e| fail(&e))?;
            }
            writer.finish().map_err(|e| fail(&e))?;
        }
        MovieFormat::Gif => {
            use image::codecs::gif::{GifEncoder, Repeat};
            use image::{Delay, Frame};
            let mut enc = GifEncoder::new_with_speed(&mut out, 10);
            enc.set_repeat(Repeat::Infinite).map_err(|e| fail(&e))?;
            for f in frames {
                let delay = Delay::from_numer_denom_ms(delay_ms as u32, 1);
                enc.encode_frame(Frame::from_parts(f.clone(), 0, 0, delay))
                    .map_err(|e| fail(&e))?;
            }
        }
    }
    Ok(out)
}

/// Read an animated PNG back into its frames (tests and the docs' checks).
pub fn decode_apng(bytes: &[u8]) -> Result<Vec<RgbaImage>, BasinsError> {
    use image::AnimationDecoder;
    let fail = |e: image::ImageError| BasinsError::Format(format!("reading the movie: {e}"));
    let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes)).map_err(fail)?;
    let frames = decoder.apng().map_err(fail)?.into_frames();
    frames
        .map(|f| f.map(|f| f.into_buffer()).map_err(fail))
        .collect()
}
