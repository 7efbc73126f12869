//! Figures of the paper's analysis, as PNG files: the basin profiles `f_n(l)`
//! and `S_n(l)` (Fig. figfands), core volume against probability (Fig. 4), the
//! collapse of `S_n` (Fig. 3), the average profile against `N` and against the
//! damping (Figs. sn and 5), and a gallery of the distinct packings (the
//! galleries of Figs. 3/4).
//!
//! Figures are drawn with plotters into memory and written in one go, so a
//! failed drawing leaves no half-written file. Values a log axis cannot show
//! (zero counts, NaN, negatives) are dropped, never passed to `log`; input
//! with nothing to draw at all is an error.

use std::ops::Range;
use std::path::Path;

use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::error::BasinsError;
use crate::model::classify::{Catalogue, analyze, diameters};
use crate::model::contact::{Contact, Wall};
use crate::study::analysis::{GammaFit, Method1, Profile};
use crate::study::census::{CensusReport, PackingCount};

/// Pixel size of [`figfands`] (two panels stacked).
pub const FIGFANDS_SIZE: (u32, u32) = (800, 1000);
/// Pixel size of [`fig4`].
pub const FIG4_SIZE: (u32, u32) = (800, 600);
/// Pixel size of [`fig3`], [`sn`] and [`fig5`] (two panels side by side).
pub const PANELS_SIZE: (u32, u32) = (1300, 560);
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
/// At most this many packings are named in a legend; the rest are counted.
const LEGEND_MAX: usize = 12;

const FONT: &str = "sans-serif";

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn drawing<E: std::fmt::Display>(e: E) -> BasinsError {
    BasinsError::Format(format!("drawing a figure: {e}"))
}

/// Draw into an RGB buffer of `size`, then encode and write the PNG.
fn render<T>(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&Area<'_>) -> Result<T, BasinsError>,
) -> Result<T, BasinsError> {
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    let out = {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(drawing)?;
        let out = draw(&root)?;
        root.present().map_err(drawing)?;
        out
    };
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| BasinsError::Format(format!("encoding {}: {e}", path.display())))?;
    std::fs::write(path, png).map_err(|e| BasinsError::io(path, e))?;
    Ok(out)
}

/// The points of `points` a log-log plot can show: finite, both coordinates
/// positive (an empty bin's `0` would be `log(0)`).
pub fn log_points(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .into_iter()
        .filter(|&(x, y)| x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0)
        .collect()
}

fn shows(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Colour of rank `k` of `total` series: Tableau 10 when it suffices, else a
/// ramp from dark blue (most probable) to light red (least), as in the paper.
fn rank_color(k: usize, total: usize) -> RGBColor {
    const TABLEAU: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    if total <= TABLEAU.len() {
        return TABLEAU[k % TABLEAU.len()];
    }
    let t = k as f64 / (total - 1).max(1) as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(mix(20.0, 240.0), mix(40.0, 120.0), mix(140.0, 110.0))
}

/// A short decimal for tick labels and legends: `0.05`, `120`, `3.2e-5`.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let decimals = (2 - e).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.1e}")
    }
}

fn superscript(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            '9' => '⁹',
            other => other,
        })
        .collect()
}

/// Ticks of a log axis: `(labelled, minor)`. Powers of ten, with 2 and 5
/// (then every digit) labelled when the axis spans few decades, so that a
/// narrow log axis still reads; every few decades only on a wide one.
fn log_ticks(range: &Range<f64>) -> (Vec<f64>, Vec<f64>) {
    let (a, b) = (range.start, range.end);
    let decades = (b / a).log10();
    if decades < 0.3 {
        // Too narrow for 1-9 multiples: ten even steps.
        return (
            (0..=10).map(|k| a + (b - a) * k as f64 / 10.0).collect(),
            Vec::new(),
        );
    }
    let (lo, hi) = (a.log10().floor() as i32, b.log10().ceil() as i32);
    let inside = |v: &f64| *v >= a * (1.0 - 1e-9) && *v <= b * (1.0 + 1e-9);
    let labelled_digits: &[f64] = if decades < 0.6 {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else if decades < 1.5 {
        &[1.0, 2.0, 3.0, 5.0]
    } else if decades < 2.6 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    // Wide axes label every few decades only.
    let every = (decades / 8.0).ceil().max(1.0) as i32;
    let mut bold = Vec::new();
    let mut light = Vec::new();
    for e in lo..=hi {
        let p = 10f64.powi(e);
        for d in 1..10 {
            let v = d as f64 * p;
            if !inside(&v) {
                continue;
            }
            if labelled_digits.contains(&(d as f64)) && (d > 1 || e.rem_euclid(every) == 0) {
                bold.push(v);
            } else if decades <= 6.0 || d == 1 {
                light.push(v);
            }
        }
    }
    (bold, light)
}

/// Tick labels: `10⁻³` on a log axis spanning two decades or more, plain
/// decimals else.
fn tick_formatter(log: bool, range: &Range<f64>) -> Box<dyn Fn(&f64) -> String> {
    if log && (range.end / range.start).log10() >= 2.6 {
        Box::new(|v: &f64| {
            let e = v.log10().round() as i32;
            match e {
                0 => "1".into(),
                1 => "10".into(),
                k => format!("10{}", superscript(&k.to_string())),
            }
        })
    } else {
        Box::new(|v: &f64| short(*v))
    }
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mark {
    Line,
    Dashed,
    Circles,
    LineCircles,
    LineSquares,
}

impl Mark {
    fn line(self) -> bool {
        !matches!(self, Mark::Circles)
    }
    fn circles(self) -> bool {
        matches!(self, Mark::Circles | Mark::LineCircles)
    }
    fn squares(self) -> bool {
        matches!(self, Mark::LineSquares)
    }
}

struct Series {
    label: Option<String>,
    color: RGBColor,
    mark: Mark,
    /// Lines break where a point cannot be shown (a gap, not a jump).
    points: Vec<(f64, f64)>,
    /// One standard error per point (vertical bars), or empty.
    errors: Vec<f64>,
}

impl Series {
    fn new(label: Option<String>, color: RGBColor, mark: Mark, points: Vec<(f64, f64)>) -> Self {
        Series {
            label,
            color,
            mark,
            points,
            errors: Vec::new(),
        }
    }
}

struct Panel {
    title: String,
    x_desc: String,
    y_desc: String,
    x_log: bool,
    y_log: bool,
    series: Vec<Series>,
    /// Vertical dashed lines (core sizes) at `x`.
    vlines: Vec<(f64, RGBColor)>,
    /// Abscissae the x axis must hold (to share it with another panel).
    x_hold: Vec<f64>,
    /// Draw `y = x` across the panel with this legend label.
    identity: Option<String>,
    /// Text next to single points: `(x, y, text)`.
    tags: Vec<(f64, f64, String)>,
    legend: Option<SeriesLabelPosition>,
    /// A line printed in the plotting area's upper left corner.
    note: Option<String>,
}

impl Panel {
    fn new(title: &str, x_desc: &str, y_desc: &str, x_log: bool, y_log: bool) -> Self {
        Panel {
            title: title.into(),
            x_desc: x_desc.into(),
            y_desc: y_desc.into(),
            x_log,
            y_log,
            series: Vec::new(),
            vlines: Vec::new(),
            x_hold: Vec::new(),
            identity: None,
            tags: Vec::new(),
            legend: None,
            note: None,
        }
    }

    fn has_data(&self) -> bool {
        self.series
            .iter()
            .flat_map(|s| &s.points)
            .any(|&(x, y)| shows(x, self.x_log) && shows(y, self.y_log))
    }
}

/// An axis range holding `values` with a margin; a fixed range when none
/// can be shown.
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|&v| shows(v, log)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return if log { 0.1..10.0 } else { 0.0..1.0 };
    }
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = ((b - a) * 0.05).max(0.15);
        10f64.powf(a - pad)..10f64.powf(b + pad)
    } else {
        let span = hi - lo;
        let pad = if span > 0.0 {
            0.05 * span
        } else {
            0.1 * lo.abs().max(1.0)
        };
        // Nonnegative data (densities) start at zero rather than below it.
        let start = if lo >= 0.0 && lo <= 0.25 * span {
            0.0
        } else {
            lo - pad
        };
        start..hi + pad
    }
}

fn draw_panel(area: &Area<'_>, panel: &Panel) -> Result<(), BasinsError> {
    let shown = |s: &Series| {
        s.points
            .iter()
            .enumerate()
            .filter(|(_, (x, y))| shows(*x, panel.x_log) && shows(*y, panel.y_log))
            .map(|(k, p)| (k, *p))
            .collect::<Vec<_>>()
    };
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for s in &panel.series {
        for (k, (x, y)) in shown(s) {
            xs.push(x);
            ys.push(y);
            if let Some(e) = s.errors.get(k).filter(|e| e.is_finite()) {
                ys.push(y + e);
            }
        }
    }
    xs.extend(panel.vlines.iter().map(|v| v.0));
    xs.extend(&panel.x_hold);
    let xr = axis_range(xs.into_iter(), panel.x_log);
    let yr = axis_range(ys.into_iter(), panel.y_log);
    // Log axes get our ticks (plotters' own leave narrow log axes bare);
    // linear axes keep plotters' 1-2-5 ticks.
    let log = |r: &Range<f64>| {
        let (bold, light) = log_ticks(r);
        r.clone()
            .log_scale()
            .with_key_points(bold)
            .with_light_points(light)
    };
    match (panel.x_log, panel.y_log) {
        (true, true) => draw_in(area, panel, log(&xr), log(&yr), xr, yr),
        (true, false) => draw_in(area, panel, log(&xr), yr.clone(), xr, yr),
        (false, true) => draw_in(area, panel, xr.clone(), log(&yr), xr, yr),
        (false, false) => draw_in(area, panel, xr.clone(), yr.clone(), xr, yr),
    }
}

/// The legend glyph of a series: one composed element whatever the mark, with
/// the unused parts transparent, so that every glyph has one type.
fn glyph<'a, DB: DrawingBackend + 'a>(
    color: RGBColor,
    mark: Mark,
    (x, y): (i32, i32),
) -> impl IntoDynElement<'a, DB, (i32, i32)> {
    let line = if mark.line() {
        ShapeStyle::from(&color).stroke_width(2)
    } else {
        ShapeStyle::from(&TRANSPARENT)
    };
    // Two segments: a gap in the middle for a dashed line, overlapping else.
    let (end, start) = if mark == Mark::Dashed {
        (7, 13)
    } else {
        (20, 0)
    };
    let circle = if mark.circles() {
        ShapeStyle::from(&color).stroke_width(2)
    } else {
        ShapeStyle::from(&TRANSPARENT)
    };
    let square = if mark.squares() {
        ShapeStyle::from(&color).stroke_width(2)
    } else {
        ShapeStyle::from(&TRANSPARENT)
    };
    EmptyElement::at((x, y))
        + PathElement::new(vec![(0, 0), (end, 0)], line)
        + PathElement::new(vec![(start, 0), (20, 0)], line)
        + Circle::new((10, 0), 4, circle)
        + Rectangle::new([(6, -4), (14, 4)], square)
}

/// The tags of `panel`, each at the first of a few places around its point
/// that stays inside the plotting area and clear of the tags placed before
/// it (text width estimated at 8.3 px per character of the 13 px font).
fn draw_tags<X, Y>(
    area: &Area<'_>,
    chart: &ChartContext<'_, BitMapBackend<'_>, Cartesian2d<X, Y>>,
    panel: &Panel,
    ok: &dyn Fn(&(f64, f64)) -> bool,
) -> Result<(), BasinsError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (px, py) = chart.plotting_area().get_pixel_range();
    let base = area.get_base_pixel();
    let mut placed: Vec<[i32; 4]> = vec![];
    for (tx, ty, text) in &panel.tags {
        if !ok(&(*tx, *ty)) {
            continue;
        }
        let (bx, by) = chart.backend_coord(&(*tx, *ty));
        let lines: Vec<&str> = text.lines().collect();
        let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        let (w, h) = ((8.3 * chars as f64) as i32 + 4, 15 * lines.len() as i32);
        let above = -4 - h;
        let candidates = [
            (7, above),
            (7, 6),
            (-w - 7, above),
            (-w - 7, 6),
            (-w / 2, above - 10),
            (-w / 2, 14),
            (7, above - 16),
            (7, 22),
        ];
        let boxed = |(dx, dy): (i32, i32)| [bx + dx, by + dy, bx + dx + w, by + dy + h];
        let inside =
            |b: &[i32; 4]| b[0] >= px.start && b[2] <= px.end && b[1] >= py.start && b[3] <= py.end;
        let clear = |b: &[i32; 4]| {
            placed
                .iter()
                .all(|p| b[2] <= p[0] || b[0] >= p[2] || b[3] <= p[1] || b[1] >= p[3])
        };
        let spot = candidates
            .iter()
            .map(|&c| boxed(c))
            .find(|b| inside(b) && clear(b))
            .or_else(|| candidates.iter().map(|&c| boxed(c)).find(inside))
            .unwrap_or_else(|| boxed(candidates[0]));
        for (k, line) in lines.iter().enumerate() {
            area.draw(&Text::new(
                line.to_string(),
                (spot[0] - base.0, spot[1] + 14 * k as i32 - base.1),
                (FONT, 13).into_font().color(&BLACK),
            ))
            .map_err(drawing)?;
        }
        placed.push(spot);
    }
    Ok(())
}

fn draw_in<X, Y>(
    area: &Area<'_>,
    panel: &Panel,
    x: X,
    y: Y,
    xr: Range<f64>,
    yr: Range<f64>,
) -> Result<(), BasinsError>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .margin_right(24)
        .caption(&panel.title, (FONT, 20))
        .x_label_area_size(50)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)
        .map_err(drawing)?;
    let xf = tick_formatter(panel.x_log, &xr);
    let yf = tick_formatter(panel.y_log, &yr);
    chart
        .configure_mesh()
        .x_desc(panel.x_desc.as_str())
        .y_desc(panel.y_desc.as_str())
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 15))
        .bold_line_style(RGBColor(232, 232, 232))
        .light_line_style(RGBColor(246, 246, 246))
        .max_light_lines(4)
        .x_label_formatter(&*xf)
        .y_label_formatter(&*yf)
        .draw()
        .map_err(drawing)?;
    let ok = |&(x, y): &(f64, f64)| shows(x, panel.x_log) && shows(y, panel.y_log);
    let clamp_y = |v: f64| v.clamp(yr.start, yr.end);
    for &(lx, color) in &panel.vlines {
        if shows(lx, panel.x_log) {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(lx, yr.start), (lx, yr.end)],
                    6,
                    5,
                    ShapeStyle::from(&color.mix(0.8)).stroke_width(1),
                ))
                .map_err(drawing)?;
        }
    }
    if let Some(label) = &panel.identity {
        let (a, b) = (xr.start.max(yr.start), xr.end.min(yr.end));
        if a < b {
            let pts: Vec<(f64, f64)> = if panel.x_log {
                (0..=50)
                    .map(|k| a * (b / a).powf(k as f64 / 50.0))
                    .map(|v| (v, v))
                    .collect()
            } else {
                vec![(a, a), (b, b)]
            };
            chart
                .draw_series(LineSeries::new(
                    pts,
                    ShapeStyle::from(&BLACK).stroke_width(2),
                ))
                .map_err(drawing)?
                .label(label.as_str())
                .legend(|c| glyph(BLACK, Mark::Line, c));
        }
    }
    for s in &panel.series {
        let style = ShapeStyle::from(&s.color).stroke_width(2);
        if s.mark.line() {
            // Fits (dashed) stay thinner than the data they describe.
            let style = if s.mark == Mark::Dashed {
                style.stroke_width(1)
            } else {
                style
            };
            // One polyline per run of showable points: a dropped bin is a gap.
            for run in s.points.split(|p| !ok(p)).filter(|r| !r.is_empty()) {
                if let [p] = run {
                    // A lone bin between empty ones: a dot, or it would vanish.
                    if s.mark != Mark::Dashed {
                        chart
                            .draw_series(std::iter::once(Circle::new(*p, 2, style.filled())))
                            .map_err(drawing)?;
                    }
                } else if s.mark == Mark::Dashed {
                    chart
                        .draw_series(DashedLineSeries::new(run.to_vec(), 8, 5, style))
                        .map_err(drawing)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(run.iter().copied(), style))
                        .map_err(drawing)?;
                }
            }
        }
        // Error bars by hand (plotters' errorbar feature is not enabled):
        // a vertical segment in data space and pixel-sized caps.
        let bar = ShapeStyle::from(&s.color).stroke_width(1);
        for (&(x, y), &e) in s.points.iter().zip(&s.errors) {
            if !(ok(&(x, y)) && e.is_finite() && e > 0.0) {
                continue;
            }
            let (lo, hi) = (clamp_y(y - e), clamp_y(y + e));
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    bar,
                )))
                .map_err(drawing)?;
            chart
                .draw_series([lo, hi].into_iter().map(|v| {
                    EmptyElement::at((x, v)) + PathElement::new(vec![(-3, 0), (3, 0)], bar)
                }))
                .map_err(drawing)?;
        }
        let marks = s.points.iter().copied().filter(|p| ok(p));
        if s.mark.circles() {
            chart
                .draw_series(marks.map(|p| Circle::new(p, 4, style)))
                .map_err(drawing)?;
        } else if s.mark.squares() {
            chart
                .draw_series(
                    marks.map(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
                )
                .map_err(drawing)?;
        }
        if let Some(label) = &s.label {
            let (color, mark) = (s.color, s.mark);
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(drawing)?
                .label(label.as_str())
                .legend(move |c| glyph(color, mark, c));
        }
    }
    draw_tags(area, &chart, panel, &ok)?;
    if let Some(note) = &panel.note {
        let (px, py) = chart.plotting_area().get_pixel_range();
        let at = (
            px.start - area.get_base_pixel().0 + 10,
            py.start - area.get_base_pixel().1 + 8,
        );
        area.draw(&Text::new(
            note.clone(),
            at,
            (FONT, 15).into_font().color(&RGBColor(90, 90, 90)),
        ))
        .map_err(drawing)?;
    }
    let labelled = panel.series.iter().any(|s| s.label.is_some()) || panel.identity.is_some();
    if let (Some(pos), true) = (panel.legend.clone(), labelled) {
        chart
            .configure_series_labels()
            .position(pos)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .margin(10)
            .draw()
            .map_err(drawing)?;
    }
    Ok(())
}

/// `(l, y)` at the bin centres of `profile` for the bins that hold runs.
fn profile_points(profile: &Profile, values: &[f64]) -> Vec<(f64, f64)> {
    (0..values.len().min(profile.edges.len().saturating_sub(1)))
        .map(|k| {
            let held = profile.counts.get(k).is_some_and(|&c| c > 0.0);
            (profile.centre(k), if held { values[k] } else { f64::NAN })
        })
        .collect()
}

/// `0.412`, or `1.5e-4` for a rare packing (not `0.000`).
fn probability(p: f64) -> String {
    if p >= 1e-3 {
        format!("{p:.3}")
    } else {
        short(p)
    }
}

/// [`profile_points`] for a linear axis: empty bins between the first and
/// the last that hold runs are zeros, not gaps (a linear axis shows zero).
fn linear_profile_points(profile: &Profile, values: &[f64]) -> Vec<(f64, f64)> {
    let mut points = profile_points(profile, values);
    let held = |k: usize| profile.counts.get(k).is_some_and(|&c| c > 0.0);
    if let (Some(first), Some(last)) = (
        (0..points.len()).find(|&k| held(k)),
        (0..points.len()).rev().find(|&k| held(k)),
    ) {
        for (k, p) in points.iter_mut().enumerate().take(last).skip(first) {
            if !held(k) {
                p.1 = 0.0;
            }
        }
    }
    points
}

fn packing_label(p: &PackingCount) -> String {
    format!("packing {} (P={})", p.id, probability(p.fraction))
}

/// Legend label of packing rank `k` of `total`: every packing up to
/// [`LEGEND_MAX`]; beyond, where neighbouring colours of the ramp cannot be
/// told apart, only its two ends.
fn capped_label(k: usize, total: usize, label: String) -> Option<String> {
    if total <= LEGEND_MAX {
        Some(label)
    } else if k == 0 {
        Some(format!("{label}, most probable"))
    } else if k + 1 == total {
        Some(format!("{label}, least probable"))
    } else {
        None
    }
}

fn nonempty_census(census: &CensusReport) -> Result<(), BasinsError> {
    if census.distinct_packings.is_empty() {
        return Err(BasinsError::Format(format!(
            "the census (N = {} {}, {} samples) found no mechanically stable packing: nothing to plot",
            census.n, census.sizes, census.samples
        )));
    }
    Ok(())
}

/// Fig. figfands: (a) the unweighted profile `f_n(l)` of every distinct packing
/// on log-log axes, Method 2 as lines (bins with runs only) and Method 1 as
/// circles with binomial error bars, dashed verticals at Method 1's core size
/// `l_c`; (b) the weighted profile `S_n(l)` of Method 2. One colour per packing
/// in both panels. [`FIGFANDS_SIZE`] pixels.
pub fn figfands(
    census: &CensusReport,
    method1: &[Method1],
    path: &Path,
) -> Result<(), BasinsError> {
    nonempty_census(census)?;
    let packings = &census.distinct_packings;
    // Method 1 runs of packings the census did not see still get a colour.
    let mut extra: Vec<usize> = method1
        .iter()
        .map(|m| m.packing)
        .filter(|id| !packings.iter().any(|p| p.id == *id))
        .collect();
    extra.sort_unstable();
    extra.dedup();
    let total = packings.len() + extra.len();
    let color_of = |id: usize| {
        let rank = packings
            .iter()
            .position(|p| p.id == id)
            .or_else(|| {
                extra
                    .iter()
                    .position(|e| *e == id)
                    .map(|k| packings.len() + k)
            })
            .unwrap_or(0);
        rank_color(rank, total)
    };
    let title = format!(
        "N = {} {}, b = {}",
        census.n,
        census.sizes,
        short(census.protocol.b_tilde)
    );
    let mut top = Panel::new(
        &format!("(a) unweighted basin profile fₙ(l), {title}"),
        "l (distance from the packing, box units)",
        "fₙ(l)",
        true,
        true,
    );
    let mut bottom = Panel::new(
        "(b) weighted basin profile Sₙ(l), Method 2",
        "l (distance from the initial state, box units)",
        "Sₙ(l)",
        true,
        true,
    );
    for (k, p) in packings.iter().enumerate() {
        let color = color_of(p.id);
        top.series.push(Series::new(
            capped_label(k, packings.len(), packing_label(p)),
            color,
            Mark::Line,
            profile_points(&p.profile, &p.profile.f),
        ));
        bottom.series.push(Series::new(
            None,
            color,
            Mark::Line,
            profile_points(&p.profile, &p.profile.s),
        ));
    }
    for id in &extra {
        let label = Some(format!("packing {id} (Method 1 only)"));
        top.series
            .push(Series::new(label, color_of(*id), Mark::Circles, Vec::new()));
    }
    for m in method1 {
        let color = color_of(m.packing);
        let mut shells: Vec<_> = m.shells.iter().collect();
        shells.sort_by(|a, b| a.l.total_cmp(&b.l));
        let mut series = Series::new(
            None,
            color,
            Mark::LineCircles,
            shells.iter().map(|s| (s.l, s.f)).collect(),
        );
        series.errors = shells.iter().map(|s| s.f_err).collect();
        top.series.push(series);
        if let Some(lc) = m.l_c {
            top.vlines.push((lc, color));
            bottom.vlines.push((lc, color));
        }
    }
    let grey = RGBColor(60, 60, 60);
    top.series.push(Series::new(
        Some("Method 2 (lines)".into()),
        grey,
        Mark::Line,
        Vec::new(),
    ));
    if !method1.is_empty() {
        top.series.push(Series::new(
            Some("Method 1 (circles), l_c dashed".into()),
            grey,
            Mark::Circles,
            Vec::new(),
        ));
    }
    top.legend = Some(SeriesLabelPosition::LowerLeft);
    if !top.has_data() {
        top.note = Some("no bin or shell with a positive fₙ".into());
    }
    if !bottom.has_data() {
        bottom.note = Some("no bin with runs".into());
    }
    // One l axis for both panels, so that they read against each other.
    let hold: Vec<f64> = [&top, &bottom]
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| &s.points))
        .filter(|&&(x, y)| shows(x, true) && shows(y, true))
        .map(|p| p.0)
        .collect();
    top.x_hold = hold.clone();
    bottom.x_hold = hold;
    render(path, FIGFANDS_SIZE, |root| {
        let (a, b) = root.split_vertically(FIGFANDS_SIZE.1 / 2);
        draw_panel(&a, &top)?;
        draw_panel(&b, &bottom)
    })
}

/// Least-squares slope of `ln y` on `ln x`; `None` without two distinct `x`.
fn log_slope(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = log_points(points.iter().copied())
        .into_iter()
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    // Relative test: all P_n equal (to rounding) leaves the slope undefined.
    if sxx.is_nan() || sxx <= 1e-24 * (1.0 + mx * mx) * n {
        return None;
    }
    let slope = sxy / sxx;
    Some((slope, my - slope * mx))
}

/// Fig. 4: Method 1's core volume `V_c` of each packing against its census
/// probability `P_n` on log-log axes, with the least-squares power law
/// `V_c ~ P_n^lambda` fitted in log space. Returns `lambda`, or `None` with
/// fewer than two distinct `P_n`. Points need a core (`v_c`) and a census
/// entry; an error when no packing has both. [`FIG4_SIZE`] pixels.
pub fn fig4(
    census: &CensusReport,
    method1: &[Method1],
    path: &Path,
) -> Result<Option<f64>, BasinsError> {
    let mut points = Vec::new();
    let mut tags = Vec::new();
    for m in method1 {
        let (Some(v), Some(p)) = (
            m.v_c,
            census.distinct_packings.iter().find(|p| p.id == m.packing),
        ) else {
            continue;
        };
        if let [(x, y)] = log_points([(p.fraction, v)])[..] {
            points.push((x, y));
            tags.push((x, y, format!("{}", p.id)));
        }
    }
    if points.is_empty() {
        return Err(BasinsError::Format(format!(
            "no packing has both a Method 1 core volume and a census probability ({} Method 1 runs, {} census packings): nothing to plot",
            method1.len(),
            census.distinct_packings.len()
        )));
    }
    let fit = log_slope(&points);
    let mut panel = Panel::new(
        &format!(
            "core volume against probability, N = {} {}",
            census.n, census.sizes
        ),
        "Pₙ (probability of packing n)",
        "V_c / V_tot (core volume)",
        true,
        true,
    );
    if let Some((lambda, c)) = fit {
        let (lo, hi) = points.iter().fold((f64::INFINITY, 0f64), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
        let line = (0..=40)
            .map(|k| lo * (hi / lo).powf(k as f64 / 40.0))
            .map(|x| (x, (c + lambda * x.ln()).exp()))
            .collect();
        panel.series.push(Series::new(
            Some(format!("fit V_c ~ P^λ, λ = {lambda:.3}")),
            RGBColor(214, 39, 40),
            Mark::Line,
            line,
        ));
    } else {
        panel.note = Some("fewer than two distinct Pₙ: no power-law fit".into());
    }
    panel.series.push(Series::new(
        Some("packings (Method 1 core, label = id)".into()),
        RGBColor(31, 119, 180),
        Mark::Circles,
        points.clone(),
    ));
    if tags.len() <= 30 {
        panel.tags = tags;
    }
    panel.legend = Some(SeriesLabelPosition::UpperLeft);
    render(path, FIG4_SIZE, |root| draw_panel(root, &panel))?;
    Ok(fit.map(|f| f.0))
}

/// The collapsed profile of one packing: `(l / theta, Sbar)` per bin with runs.
fn collapse(profile: &Profile, fraction: f64, g: &GammaFit) -> Vec<(f64, f64)> {
    let lg = libm::lgamma(g.k);
    profile_points(profile, &profile.s)
        .into_iter()
        .map(|(l, s)| {
            // The paper's caption writes exp(-l/theta); a Gamma density collapses
            // onto slope 1 only with exp(+l/theta), which is what is used here.
            let ln = ((s / fraction).ln() + g.theta.ln() + lg + l / g.theta) / (g.k - 1.0);
            (l / g.theta, ln.exp())
        })
        .collect()
}

/// Fig. 3: (a) `S_n(l)` of every packing on log-log axes; (b) the collapse of
/// the normalised profiles `S = S_n / P_n` of the packings with a Gamma fit of
/// `k > 1`: `Sbar = [S theta Gamma(k) e^(l/theta)]^(1/(k-1))` against
/// `lbar = l / theta`, with the line of slope 1. [`PANELS_SIZE`] pixels.
pub fn fig3(census: &CensusReport, path: &Path) -> Result<(), BasinsError> {
    nonempty_census(census)?;
    let packings = &census.distinct_packings;
    let total = packings.len();
    let mut left = Panel::new(
        &format!(
            "(a) Sₙ(l), N = {} {}, b = {}",
            census.n,
            census.sizes,
            short(census.protocol.b_tilde)
        ),
        "l (box units)",
        "Sₙ(l)",
        true,
        true,
    );
    let mut right = Panel::new(
        "(b) collapse of Sₙ / Pₙ onto a Gamma law",
        "scaled distance l / θ",
        "scaled profile [S θ Γ(k) exp(l/θ)]^(1/(k−1))",
        true,
        true,
    );
    let mut collapsed = 0;
    for (k, p) in packings.iter().enumerate() {
        let color = rank_color(k, total);
        let label = capped_label(k, total, packing_label(p));
        left.series.push(Series::new(
            label,
            color,
            Mark::Line,
            profile_points(&p.profile, &p.profile.s),
        ));
        if let Some(g) = p
            .profile
            .gamma
            .filter(|g| g.k > 1.0 && g.theta > 0.0 && p.fraction > 0.0)
        {
            right.series.push(Series::new(
                None,
                color,
                Mark::Circles,
                collapse(&p.profile, p.fraction, &g),
            ));
            collapsed += 1;
        }
    }
    left.legend = Some(SeriesLabelPosition::LowerLeft);
    if collapsed > 0 {
        right.identity = Some("slope 1".into());
        // The note, if any, sits upper left; the collapse leaves lower right free.
        right.legend = Some(SeriesLabelPosition::LowerRight);
        if collapsed < total {
            right.note = Some(format!(
                "{} of {total} packings have a Gamma fit with k > 1",
                collapsed
            ));
        }
    } else {
        right.note = Some("no packing has a Gamma fit with k > 1".into());
    }
    if !left.has_data() {
        left.note = Some("no bin with runs".into());
    }
    render(path, PANELS_SIZE, |root| {
        let (a, b) = root.split_horizontally(PANELS_SIZE.0 / 2);
        draw_panel(&a, &left)?;
        draw_panel(&b, &right)
    })
}

/// Figs. sn and 5: the average profile of each report on linear axes (with its
/// Gamma fit dashed) and the fit's `k` and `100 theta` against `param`.
fn profile_family(
    reports: &[CensusReport],
    path: &Path,
    param: impl Fn(&CensusReport) -> f64,
    label: impl Fn(&CensusReport) -> String,
    titles: [&str; 2],
    param_desc: &str,
) -> Result<(), BasinsError> {
    if reports.is_empty() {
        return Err(BasinsError::Format(
            "no census reports: nothing to plot".into(),
        ));
    }
    let mut order: Vec<&CensusReport> = reports.iter().collect();
    order.sort_by(|a, b| param(a).total_cmp(&param(b)));
    let mut left = Panel::new(
        titles[0],
        "l (distance from the initial state, box units)",
        "S(l)",
        false,
        false,
    );
    let mut right = Panel::new(titles[1], param_desc, "k, 100 θ", true, true);
    let mut ks = Vec::new();
    let mut thetas = Vec::new();
    for (k, r) in order.iter().enumerate() {
        let color = rank_color(k, order.len());
        let prof = &r.average_profile;
        let s = linear_profile_points(prof, &prof.s);
        let empty = if s.iter().any(|p| p.1.is_finite()) {
            ""
        } else {
            " (no runs)"
        };
        left.series.push(Series::new(
            Some(format!("{}{empty}", label(r))),
            color,
            Mark::Line,
            s,
        ));
        if let Some(g) = prof.gamma {
            let bins = prof.s.len().min(prof.edges.len().saturating_sub(1));
            // The fit is normalised; S(l) integrates to the weight it holds.
            let weight: f64 = (0..bins)
                .map(|j| prof.s[j] * (prof.edges[j + 1] - prof.edges[j]))
                .filter(|v| v.is_finite())
                .sum();
            // A smooth curve over the bins that hold runs, not out to sqrt(2N).
            let held: Vec<usize> = (0..bins)
                .filter(|&j| prof.counts.get(j).is_some_and(|&c| c > 0.0))
                .collect();
            if let (true, Some(&first), Some(&last)) = (weight > 0.0, held.first(), held.last()) {
                let (a, b) = (prof.edges[first], prof.edges[last + 1]);
                let fit = (0..=120)
                    .map(|j| a + (b - a) * j as f64 / 120.0)
                    .map(|l| (l, weight * g.density(l)))
                    .collect();
                left.series
                    .push(Series::new(None, color, Mark::Dashed, fit));
            }
            ks.push((param(r), g.k));
            thetas.push((param(r), 100.0 * g.theta));
        }
    }
    left.series.push(Series::new(
        Some("Gamma fit (dashed)".into()),
        RGBColor(60, 60, 60),
        Mark::Dashed,
        Vec::new(),
    ));
    left.legend = Some(SeriesLabelPosition::UpperRight);
    if !left.has_data() {
        left.note = Some("no bin with runs".into());
    }
    right.series.push(Series::new(
        Some("k".into()),
        RGBColor(31, 119, 180),
        Mark::LineCircles,
        ks,
    ));
    right.series.push(Series::new(
        Some("100 θ".into()),
        RGBColor(214, 39, 40),
        Mark::LineSquares,
        thetas,
    ));
    right.legend = Some(SeriesLabelPosition::UpperRight);
    if !right.has_data() {
        right.note = Some("no report has a Gamma fit".into());
    }
    render(path, PANELS_SIZE, |root| {
        let (a, b) = root.split_horizontally(PANELS_SIZE.0 * 3 / 5);
        draw_panel(&a, &left)?;
        draw_panel(&b, &right)
    })
}

/// Fig. sn: the average weighted profile `S(l)` of each report (one per
/// system size, legend `N = 4 bi`) on linear axes, its Gamma fit dashed, and
/// the fit's `k` and `100 theta` against `N` on log-log axes. [`PANELS_SIZE`]
/// pixels; an error when `reports` is empty.
pub fn sn(reports: &[CensusReport], path: &Path) -> Result<(), BasinsError> {
    let b: Vec<String> = reports.iter().map(|r| short(r.protocol.b_tilde)).collect();
    let mut bs = b.clone();
    bs.dedup();
    let title = if bs.len() == 1 {
        format!("(a) average profile S(l), b = {}", bs[0])
    } else {
        "(a) average profile S(l)".to_string()
    };
    profile_family(
        reports,
        path,
        |r| r.n as f64,
        |r| format!("N = {} {}", r.n, r.sizes),
        [&title, "(b) Gamma fit of S(l) against N"],
        "N (disks)",
    )
}

/// Fig. 5: the average weighted profile `S(l)` of each report (one per
/// damping, legend `b = 0.01`) on linear axes, its Gamma fit dashed, and the
/// fit's `k` and `100 theta` against `b_tilde` on log-log axes.
/// [`PANELS_SIZE`] pixels; an error when `reports` is empty.
pub fn fig5(reports: &[CensusReport], path: &Path) -> Result<(), BasinsError> {
    let title = match reports.first() {
        Some(r) if reports.iter().all(|q| q.n == r.n && q.sizes == r.sizes) => {
            format!("(a) average profile S(l), N = {} {}", r.n, r.sizes)
        }
        _ => "(a) average profile S(l)".to_string(),
    };
    profile_family(
        reports,
        path,
        |r| r.protocol.b_tilde,
        |r| format!("b = {}", short(r.protocol.b_tilde)),
        [&title, "(b) Gamma fit of S(l) against damping"],
        "b (dimensionless damping)",
    )
}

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
pub fn pareto(
    report: &crate::study::accuracy::AccuracyReport,
    path: &Path,
) -> Result<(), BasinsError> {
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
                 value: &dyn Fn(&crate::study::accuracy::Row) -> f64,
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
            let color = if r.precision == crate::model::Precision::F32 {
                RGBColor(214, 39, 40)
            } else if k == 0 {
                RGBColor(0, 0, 0)
            } else {
                RGBColor(31, 119, 180)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An exact Gamma profile collapses onto `Sbar = lbar` (with `exp(+l/theta)`).
    #[test]
    fn an_exact_gamma_profile_collapses_onto_slope_one() {
        let g = GammaFit {
            mean: 0.27,
            k: 9.0,
            theta: 0.03,
        };
        let options = crate::study::analysis::ProfileOptions::default();
        let mut profile = Profile::method2(&[0.2, 0.3], 100, 4, 8, 1.0, &options);
        let fraction = 0.4;
        for k in 0..profile.s.len() {
            profile.counts[k] = 1.0;
            profile.s[k] = fraction * g.density(profile.centre(k));
        }
        for (lbar, sbar) in collapse(&profile, fraction, &g) {
            assert!((sbar / lbar - 1.0).abs() < 1e-9, "{lbar} {sbar}");
        }
    }

    #[test]
    fn log_slope_needs_two_distinct_abscissae() {
        assert_eq!(log_slope(&[(0.1, 1.0)]), None);
        assert_eq!(log_slope(&[(0.1, 1.0), (0.1, 2.0)]), None);
        let (s, c) = log_slope(&[
            (0.1, 2.0 * 0.1f64.powf(1.5)),
            (0.4, 2.0 * 0.4f64.powf(1.5)),
            (0.0, 5.0),
        ])
        .unwrap();
        assert!((s - 1.5).abs() < 1e-12 && (c - 2f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn ticks_and_numbers_read_well() {
        assert_eq!(short(0.01), "0.01");
        assert_eq!(short(10.0), "10");
        assert_eq!(short(0.123456), "0.123");
        assert_eq!(short(3.2e-5), "3.2e-5");
        let f = tick_formatter(true, &(1e-4..1.0));
        assert_eq!(f(&1e-3), "10⁻³");
        assert_eq!(f(&1.0), "1");
        assert_eq!(tick_formatter(true, &(0.3..3.0))(&2.0), "2");
        // Wide log axes label powers of ten only; narrow ones 1-2-3-5 too.
        let (bold, light) = log_ticks(&(1e-4..1.5));
        assert_eq!(bold.len(), 5, "{bold:?}");
        assert!(light.iter().any(|v| (v - 2e-3).abs() < 1e-12));
        let (bold, _) = log_ticks(&(2.5..30.0));
        let want = [3.0, 5.0, 10.0, 20.0, 30.0];
        assert_eq!(bold.len(), want.len(), "{bold:?}");
        assert!(
            bold.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9),
            "{bold:?}"
        );
    }
}
