//! The plotting kit the figures share: a figure drawn into memory and written
//! in one go ([`render`]), panels of labelled series on linear or log axes
//! ([`Panel`], [`draw_panel`]), log-axis ticks, rank colours, short numbers.

use std::ops::Range;
use std::path::Path;

use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::error::BasinsError;
use crate::study::census::CensusReport;

pub(super) const FONT: &str = "sans-serif";

pub(super) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

pub(super) fn drawing<E: std::fmt::Display>(e: E) -> BasinsError {
    BasinsError::Format(format!("drawing a figure: {e}"))
}

/// Draw into an RGB buffer of `size`, then encode and write the PNG.
pub(super) fn render<T>(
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
    crate::output::write_bytes_atomic(path, &png)?;
    Ok(out)
}

/// Where a figure of two panels is cut in two.
#[derive(Clone, Copy, Debug)]
pub(super) enum Split {
    /// First panel above, this many pixels high.
    Above(u32),
    /// First panel on the left, this many pixels wide.
    Left(u32),
}

/// [`render`] two panels into one figure, cut at `split`.
pub(super) fn render_pair(
    path: &Path,
    size: (u32, u32),
    split: Split,
    first: &Panel,
    second: &Panel,
) -> Result<(), BasinsError> {
    render(path, size, |root| {
        let (a, b) = match split {
            Split::Above(h) => root.split_vertically(h),
            Split::Left(w) => root.split_horizontally(w),
        };
        draw_panel(&a, first)?;
        draw_panel(&b, second)
    })
}

/// The points of `points` a log-log plot can show: finite, both coordinates
/// positive (an empty bin's `0` would be `log(0)`).
pub fn log_points(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .into_iter()
        .filter(|&(x, y)| x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0)
        .collect()
}

pub(super) fn shows(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Tableau 10, the colours of the first ten ranks.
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
/// Tableau blue and red, for figures with two kinds of series.
pub(super) const BLUE: RGBColor = TABLEAU[0];
pub(super) const RED: RGBColor = TABLEAU[1];
/// Tableau green, for a third kind of series.
pub(super) const GREEN: RGBColor = TABLEAU[2];
/// Tableau orange and purple, for a fourth and fifth.
pub(super) const ORANGE: RGBColor = TABLEAU[3];
pub(super) const PURPLE: RGBColor = TABLEAU[4];
/// Legend entries that stand for a kind of mark rather than one series.
pub(super) const KEY_GREY: RGBColor = RGBColor(60, 60, 60);

/// Colour of rank `k` of `total` series: Tableau 10 when it suffices, else a
/// ramp from dark blue (most probable) to light red (least), as in the paper.
pub(super) fn rank_color(k: usize, total: usize) -> RGBColor {
    if total <= TABLEAU.len() {
        return TABLEAU[k % TABLEAU.len()];
    }
    let t = k as f64 / (total - 1).max(1) as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    RGBColor(mix(20.0, 240.0), mix(40.0, 120.0), mix(140.0, 110.0))
}

/// A short decimal for tick labels and legends: `0.05`, `120`, `3.2e-5`.
pub(super) fn short(v: f64) -> String {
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
pub(super) fn tick_formatter(log: bool, range: &Range<f64>) -> Box<dyn Fn(&f64) -> String> {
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
pub(super) enum Mark {
    Line,
    Dashed,
    Circles,
    LineCircles,
    LineSquares,
    Squares,
}

impl Mark {
    fn line(self) -> bool {
        !matches!(self, Mark::Circles | Mark::Squares)
    }
    fn circles(self) -> bool {
        matches!(self, Mark::Circles | Mark::LineCircles)
    }
    fn squares(self) -> bool {
        matches!(self, Mark::LineSquares | Mark::Squares)
    }
}

pub(super) struct Series {
    pub(super) label: Option<String>,
    pub(super) color: RGBColor,
    pub(super) mark: Mark,
    /// Lines break where a point cannot be shown (a gap, not a jump).
    pub(super) points: Vec<(f64, f64)>,
    /// One standard error per point (vertical bars), or empty.
    pub(super) errors: Vec<f64>,
}

impl Series {
    pub(super) fn new(
        label: Option<String>,
        color: RGBColor,
        mark: Mark,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Series {
            label,
            color,
            mark,
            points,
            errors: Vec::new(),
        }
    }

    /// A series with no points, only a legend entry: a key to a kind of mark.
    pub(super) fn legend_only(label: &str, color: RGBColor, mark: Mark) -> Self {
        Series::new(Some(label.into()), color, mark, Vec::new())
    }
}

pub(super) struct Panel {
    pub(super) title: String,
    pub(super) x_desc: String,
    pub(super) y_desc: String,
    pub(super) x_log: bool,
    pub(super) y_log: bool,
    pub(super) series: Vec<Series>,
    /// Vertical dashed lines (core sizes) at `x`.
    pub(super) vlines: Vec<(f64, RGBColor)>,
    /// Abscissae the x axis must hold (to share it with another panel).
    pub(super) x_hold: Vec<f64>,
    /// Draw `y = x` across the panel with this legend label.
    pub(super) identity: Option<String>,
    /// Text next to single points: `(x, y, text)`.
    pub(super) tags: Vec<(f64, f64, String)>,
    pub(super) legend: Option<SeriesLabelPosition>,
    /// A line printed in the plotting area's upper left corner.
    pub(super) note: Option<String>,
}

impl Panel {
    pub(super) fn new(title: &str, x_desc: &str, y_desc: &str, x_log: bool, y_log: bool) -> Self {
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

    /// Say `note` in the panel when it has nothing to show.
    pub(super) fn note_if_empty(&mut self, note: &str) {
        if !self.has_data() {
            self.note = Some(note.into());
        }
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

pub(super) fn draw_panel(area: &Area<'_>, panel: &Panel) -> Result<(), BasinsError> {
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

/// `0.412`, or `1.5e-4` for a rare packing (not `0.000`).
pub(super) fn probability(p: f64) -> String {
    if p >= 1e-3 {
        format!("{p:.3}")
    } else {
        short(p)
    }
}

pub(super) fn nonempty_census(census: &CensusReport) -> Result<(), BasinsError> {
    if census.distinct_packings.is_empty() {
        return Err(BasinsError::Format(format!(
            "the census (N = {} {}, {} samples) found no mechanically stable packing: nothing to plot",
            census.n, census.sizes, census.samples
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
