//! The paper's figures: the basin profiles `f_n(l)` and `S_n(l)` (Fig.
//! figfands), core volume against probability (Fig. 4), the collapse of `S_n`
//! (Fig. 3), and the average profile against `N` and against the damping
//! (Figs. sn and 5).

use std::path::Path;

use plotters::prelude::*;

use super::kit::{
    BLUE, GREEN, KEY_GREY, Mark, ORANGE, PURPLE, Panel, RED, Series, Split, draw_panel, log_points,
    nonempty_census, probability, rank_color, render, render_pair, short, shows,
};
use crate::error::BasinsError;
use crate::study::analysis::line_fits::{BOOTSTRAP_RESAMPLES, LineFits, Moments, fit_lines};
use crate::study::analysis::{GammaFit, Method1, PowerLaw, Profile};
use crate::study::census::{CensusReport, PackingCount};

/// Pixel size of [`figfands`] (two panels stacked).
pub const FIGFANDS_SIZE: (u32, u32) = (800, 1000);
/// Pixel size of [`fig4`].
pub const FIG4_SIZE: (u32, u32) = (800, 600);
/// Pixel size of [`fig3`], [`sn`] and [`fig5`] (two panels side by side).
pub const PANELS_SIZE: (u32, u32) = (1300, 560);
/// At most this many packings are named in a legend; the rest are counted.
const LEGEND_MAX: usize = 12;

/// `(l, y)` at the bin centres of `profile` for the bins that hold runs.
fn profile_points(profile: &Profile, values: &[f64]) -> Vec<(f64, f64)> {
    (0..values.len().min(profile.edges.len().saturating_sub(1)))
        .map(|k| {
            let held = profile.counts.get(k).is_some_and(|&c| c > 0.0);
            (profile.centre(k), if held { values[k] } else { f64::NAN })
        })
        .collect()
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

/// `N = 4 bi, b = 1`: the system and damping of a census, for titles.
fn census_title(census: &CensusReport) -> String {
    format!(
        "N = {} {}, b = {}",
        census.n,
        census.sizes,
        short(census.protocol.b_tilde)
    )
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

/// Method 2's `f_n(l)` is drawn only in bins with at least this many runs:
/// a bin whose shell holds less than one start shows `f > 1` whenever a
/// run lands in it, with an error bar down to 0, and a few such bins at
/// small `l` read as an impossible fraction above 1 (docs/analysis.md).
pub const FIGFANDS_MIN_RUNS: f64 = 5.0;

/// Fig. figfands: (a) the unweighted profile `f_n(l)` of every distinct packing
/// on log-log axes, Method 2 as lines with Poisson error bars (bins of at
/// least [`FIGFANDS_MIN_RUNS`] runs) and Method 1 as circles with binomial
/// error bars, dashed verticals at Method 1's core size `l_c`; (b) the
/// weighted profile `S_n(l)` of Method 2. One colour per packing in both
/// panels. [`FIGFANDS_SIZE`] pixels.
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
    let title = census_title(census);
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
        let sampled = |k: usize| {
            p.profile
                .counts
                .get(k)
                .is_some_and(|&c| c >= FIGFANDS_MIN_RUNS)
        };
        let mut f = Series::new(
            capped_label(k, packings.len(), packing_label(p)),
            color,
            Mark::Line,
            profile_points(&p.profile, &p.profile.f)
                .into_iter()
                .enumerate()
                .map(|(k, (l, f))| (l, if sampled(k) { f } else { f64::NAN }))
                .collect(),
        );
        f.errors = p.profile.f_err.clone();
        top.series.push(f);
        bottom.series.push(Series::new(
            None,
            color,
            Mark::Line,
            profile_points(&p.profile, &p.profile.s),
        ));
    }
    for id in &extra {
        let label = format!("packing {id} (Method 1 only)");
        top.series
            .push(Series::legend_only(&label, color_of(*id), Mark::Circles));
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
    top.series.push(Series::legend_only(
        "Method 2 (lines, bins of >= 5 runs)",
        KEY_GREY,
        Mark::Line,
    ));
    if !method1.is_empty() {
        top.series.push(Series::legend_only(
            "Method 1 (circles), l_c dashed",
            KEY_GREY,
            Mark::Circles,
        ));
    }
    top.legend = Some(SeriesLabelPosition::LowerLeft);
    top.note_if_empty("no bin or shell with a positive fₙ");
    bottom.note_if_empty("no bin with runs");
    // One l axis for both panels, so that they read against each other.
    let hold: Vec<f64> = [&top, &bottom]
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| &s.points))
        .filter(|&&(x, y)| shows(x, true) && shows(y, true))
        .map(|p| p.0)
        .collect();
    top.x_hold = hold.clone();
    bottom.x_hold = hold;
    render_pair(
        path,
        FIGFANDS_SIZE,
        Split::Above(FIGFANDS_SIZE.1 / 2),
        &top,
        &bottom,
    )
}

/// The exponents the paper's fig4 draws for reference: `V_c ~ P_n` and its
/// fitted `lambda ~ 7.5`.
pub const FIG4_PAPER_SLOPES: [f64; 2] = [1.0, 7.5];

/// Fig. 4: Method 1's core volume `V_c` of each packing against its census
/// probability `P_n` on log-log axes, with `V_c ~ P_n^lambda` fitted on the
/// log axes by every [`LineFitMethod`] (bootstrap intervals over packings,
/// [`BOOTSTRAP_RESAMPLES`] from seed 1) and the paper's reference slopes
/// [`FIG4_PAPER_SLOPES`] through the points' centroid. Returns the fits, or
/// `None` with fewer than two distinct `P_n`. Points need a core (`v_c`) and
/// a census entry; an error when no packing has both. [`FIG4_SIZE`] pixels.
pub fn fig4(
    census: &CensusReport,
    method1: &[Method1],
    path: &Path,
) -> Result<Option<LineFits>, BasinsError> {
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
    let logs: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let fits = fit_lines(&logs, BOOTSTRAP_RESAMPLES, 1);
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
    if let Some(fits) = &fits {
        // Every fit passes through the centroid; the reference lines too.
        let (mx, my) = Moments::of(&logs).map_or((0.0, 0.0), |m| (m.mean_x, m.mean_y));
        let colours = [RED, GREEN, ORANGE, PURPLE];
        for (fit, colour) in fits.fits.iter().zip(colours) {
            let label = format!("{}: λ = {:.2}", fit.method.label(), fit.slope);
            let line = clipped_line(&logs, |x| fit.at(x));
            panel
                .series
                .push(Series::new(Some(label), colour, Mark::Line, line));
        }
        // Light grey for slope 1, dark for the paper's fit, so the legend
        // tells the two dashed lines apart.
        for (slope, grey) in FIG4_PAPER_SLOPES.into_iter().zip([170, 40]) {
            let line = clipped_line(&logs, |x| my + slope * (x - mx));
            let label = format!("paper's reference, slope {slope}");
            let colour = RGBColor(grey, grey, grey);
            panel
                .series
                .push(Series::new(Some(label), colour, Mark::Dashed, line));
        }
        panel.title = format!(
            "{} (r = {:.2}, {} packings)",
            panel.title, fits.r, fits.points
        );
    } else {
        panel.note = Some("fewer than two distinct Pₙ: no power-law fit".into());
    }
    panel.series.push(Series::new(
        Some("packings (Method 1 core, label = id)".into()),
        BLUE,
        Mark::Circles,
        points.clone(),
    ));
    if tags.len() <= 30 {
        panel.tags = tags;
    }
    // A weak positive correlation leaves the upper left emptiest.
    panel.legend = Some(SeriesLabelPosition::UpperLeft);
    render(path, FIG4_SIZE, |root| draw_panel(root, &panel))?;
    Ok(fits)
}

/// The line `ln y = line(ln x)` across the points' `ln x` range, as points
/// back on the linear axes, kept inside their `ln y` range: a steep fit
/// would otherwise stretch the axis over decades no packing reaches.
fn clipped_line(logs: &[(f64, f64)], line: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let range = |f: fn(&(f64, f64)) -> f64| {
        logs.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (x_lo, x_hi) = range(|p| p.0);
    let (y_lo, y_hi) = range(|p| p.1);
    (0..=200)
        .map(|k| x_lo + (x_hi - x_lo) * k as f64 / 200.0)
        .map(|x| (x, line(x)))
        .filter(|&(_, y)| (y_lo..=y_hi).contains(&y))
        .map(|(x, y)| (x.exp(), y.exp()))
        .collect()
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
        &format!("(a) Sₙ(l), {}", census_title(census)),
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
    left.note_if_empty("no bin with runs");
    render_pair(
        path,
        PANELS_SIZE,
        Split::Left(PANELS_SIZE.0 / 2),
        &left,
        &right,
    )
}

/// The power laws of the Gamma parameters against a report parameter:
/// `k ~ x^a` and `theta ~ x^b`, fitted to the reports' values with their
/// sampling errors (`None` where fewer than three reports have errors).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GammaLaws {
    pub k: Option<PowerLaw>,
    pub theta: Option<PowerLaw>,
}

/// What sets fig. sn apart from fig. 5: power laws fitted against
/// `reference`, and profiles normalised to unit area.
struct FamilyStyle {
    reference: Option<ReferenceLaws>,
    normalise: bool,
}

/// The reference laws' lines: light, under the fits.
const REFERENCE_GREY: RGBColor = RGBColor(170, 170, 170);

/// A law drawn for comparison: `k ~ x^k` and `theta ~ x^theta`, with the
/// name it is shown under ("paper").
pub struct ReferenceLaws {
    pub name: &'static str,
    /// The parameter's symbol in the legend ("N").
    pub variable: &'static str,
    pub k: f64,
    pub theta: f64,
}

/// Figs. sn and 5: the average profile of each report on linear axes (with its
/// Gamma fit dashed) and the fit's `k` and `100 theta` against `param`, with
/// their standard errors; with `reference`, power laws fitted to both (drawn
/// dashed, exponents with 95% intervals in the legend) and the reference
/// exponents drawn through the fits' values at the range's geometric centre.
fn profile_family(
    reports: &[CensusReport],
    path: &Path,
    param: impl Fn(&CensusReport) -> f64,
    label: impl Fn(&CensusReport) -> String,
    titles: [&str; 2],
    param_desc: &str,
    style: FamilyStyle,
) -> Result<GammaLaws, BasinsError> {
    let FamilyStyle {
        reference,
        normalise,
    } = style;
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
        if normalise { "S(l) / ∫ S dl" } else { "S(l)" },
        false,
        false,
    );
    let mut right = Panel::new(titles[1], param_desc, "k, 100 θ", true, true);
    // (x, value, sigma of ln value) of k and of 100 theta.
    let mut ks = Vec::new();
    let mut thetas = Vec::new();
    for (k, r) in order.iter().enumerate() {
        let color = rank_color(k, order.len());
        let prof = &r.average_profile;
        let bins = prof.s.len().min(prof.edges.len().saturating_sub(1));
        // S(l) integrates to the weight it holds (sum P_n^2).
        let weight: f64 = (0..bins)
            .map(|j| prof.s[j] * (prof.edges[j + 1] - prof.edges[j]))
            .filter(|v| v.is_finite())
            .sum();
        // Normalised, every N's profile shows at one scale (sum P_n^2
        // falls from 1 at N = 2 to 1/samples at N = 100).
        let scale = if normalise && weight > 0.0 {
            1.0 / weight
        } else {
            1.0
        };
        let shown: Vec<f64> = prof.s.iter().map(|v| v * scale).collect();
        let s = linear_profile_points(prof, &shown);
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
            // A smooth curve over the bins that hold runs, not out to sqrt(2N).
            let held: Vec<usize> = (0..bins)
                .filter(|&j| prof.counts.get(j).is_some_and(|&c| c > 0.0))
                .collect();
            if let (true, Some(&first), Some(&last)) = (weight > 0.0, held.first(), held.last()) {
                let (a, b) = (prof.edges[first], prof.edges[last + 1]);
                let fit = (0..=120)
                    .map(|j| a + (b - a) * j as f64 / 120.0)
                    .map(|l| (l, scale * weight * g.density(l)))
                    .collect();
                left.series
                    .push(Series::new(None, color, Mark::Dashed, fit));
            }
            let [k_err, theta_err] = g.log_errors.unwrap_or([f64::NAN; 2]);
            ks.push((param(r), g.k, k_err));
            thetas.push((param(r), 100.0 * g.theta, theta_err));
        }
    }
    left.series.push(Series::legend_only(
        "Gamma fit (dashed)",
        KEY_GREY,
        Mark::Dashed,
    ));
    left.legend = Some(SeriesLabelPosition::UpperRight);
    left.note_if_empty("no bin with runs");
    let laws = GammaLaws {
        k: PowerLaw::fit(&ks),
        theta: PowerLaw::fit(&thetas),
    };
    let with_bars = |name: &str, color, mark, points: &[(f64, f64, f64)]| {
        let mut series = Series::new(
            Some(name.into()),
            color,
            mark,
            points.iter().map(|p| (p.0, p.1)).collect(),
        );
        // sigma(ln y) is a relative error: y sigma in data units.
        series.errors = points.iter().map(|p| p.1 * p.2).collect();
        series
    };
    let range = ks
        .iter()
        .map(|p| p.0)
        .fold(None, |r: Option<(f64, f64)>, x| match r {
            Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
            None => Some((x, x)),
        });
    if let (Some(reference), Some((lo, hi))) = (&reference, range) {
        let curve = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
            (0..=40)
                .map(|j| lo * (hi / lo).powf(j as f64 / 40.0))
                .map(|x| (x, f(x)))
                .collect()
        };
        for (law, color, symbol, paper_exponent) in [
            (laws.k, BLUE, "k", reference.k),
            (laws.theta, RED, "θ", reference.theta),
        ] {
            let Some(law) = law else { continue };
            // The reference exponent through the fit's value at the
            // geometric centre of the range: only the slopes differ. Drawn
            // first and light, so that the fit stays visible on it.
            let centre = (lo * hi).sqrt();
            let at_centre = law.at(centre);
            right.series.push(Series::new(
                None,
                REFERENCE_GREY,
                Mark::Line,
                curve(&|x| at_centre * (x / centre).powf(paper_exponent)),
            ));
            right.series.push(Series::new(
                Some(format!(
                    "{symbol} ~ {}^{:.2} [{:.2}, {:.2}]",
                    reference.variable,
                    law.exponent,
                    law.exponent_interval[0],
                    law.exponent_interval[1]
                )),
                color,
                Mark::Dashed,
                curve(&|x| law.at(x)),
            ));
        }
        right.series.push(Series::legend_only(
            &format!(
                "{}: k ~ {v}^{}, θ ~ {v}^{}",
                reference.name,
                short(reference.k),
                short(reference.theta),
                v = reference.variable
            ),
            REFERENCE_GREY,
            Mark::Line,
        ));
    }
    // Room around the end points, so that neither sits on the frame.
    if let Some((lo, hi)) = range {
        right.x_hold = vec![lo / 1.3, hi * 1.3];
    }
    // The points last, over the lines.
    right.series.push(with_bars("k", BLUE, Mark::Circles, &ks));
    right
        .series
        .push(with_bars("100 θ", RED, Mark::Squares, &thetas));
    // k rises to the right: the upper left stays free.
    right.legend = Some(SeriesLabelPosition::UpperLeft);
    right.note_if_empty("no report has a Gamma fit");
    render_pair(
        path,
        PANELS_SIZE,
        Split::Left(PANELS_SIZE.0 * 3 / 5),
        &left,
        &right,
    )?;
    Ok(laws)
}

/// Fig. sn: the average weighted profile `S(l)` of each report (one per
/// system size, legend `N = 4 bi`), normalised to unit area so that every N
/// shows, on linear axes, its Gamma fit dashed, and
/// the fit's `k` and `100 theta` against `N` on log-log axes with their
/// errors, power laws fitted to both and the paper's `k ~ sqrt(N)` and
/// `theta ~ N^(-1/4)` drawn through them. [`PANELS_SIZE`] pixels; an error
/// when `reports` is empty. Returns the fitted laws.
pub fn sn(reports: &[CensusReport], path: &Path) -> Result<GammaLaws, BasinsError> {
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
        FamilyStyle {
            reference: Some(ReferenceLaws {
                name: "paper",
                variable: "N",
                k: 0.5,
                theta: -0.25,
            }),
            normalise: true,
        },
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
        FamilyStyle {
            reference: None,
            normalise: false,
        },
    )
    .map(|_| ())
}

/// Pixel size of [`methods_with_rattlers`] (two panels stacked).
pub const METHODS_SIZE: (u32, u32) = (800, 1000);

/// The paper's Fig. "difference": `f_n(l)` of one packing by Method 1
/// (circles, binomial errors) and Method 2 (lines, Poisson errors, bins of at
/// least [`FIGFANDS_MIN_RUNS`] runs) on linear-log (top) and log-log (bottom)
/// axes, `l_c` dashed. One Method 2 line per census: give the census with
/// `l` over every disk and the one with `l` over the backbone only (`merge
/// --exclude-rattlers`) to see how much of the gap the rattlers make.
pub fn methods_with_rattlers(
    censuses: &[CensusReport],
    method1: &Method1,
    path: &Path,
) -> Result<(), BasinsError> {
    let first = censuses
        .first()
        .ok_or_else(|| BasinsError::invalid("no census given"))?;
    let entry = |c: &CensusReport| {
        c.distinct_packings
            .iter()
            .find(|p| p.id == method1.packing)
            .cloned()
    };
    let p = entry(first).ok_or_else(|| {
        BasinsError::Format(format!(
            "the census never reached packing {} (Method 1's packing)",
            method1.packing
        ))
    })?;
    let noun = if p.rattlers == 1 {
        "rattler"
    } else {
        "rattlers"
    };
    let title = format!(
        "packing {} (P={}, {} {noun}), {}",
        p.id,
        probability(p.fraction),
        p.rattlers,
        census_title(first)
    );
    let mut panels = [
        Panel::new(
            &format!("fₙ(l), linear l: {title}"),
            "l (distance from the packing, box units)",
            "fₙ(l)",
            false,
            true,
        ),
        Panel::new(
            "fₙ(l), log-log",
            "l (distance from the packing, box units)",
            "fₙ(l)",
            true,
            true,
        ),
    ];
    if method1.shells.is_empty() {
        return Err(BasinsError::Format(format!(
            "the Method 1 result of packing {} has no shells",
            method1.packing
        )));
    }
    let colors = [BLUE, GREEN];
    for (c, census) in censuses.iter().enumerate() {
        let Some(p) = entry(census) else {
            continue;
        };
        let label = if census.distance_without_rattlers {
            "Method 2, l over the backbone only"
        } else {
            "Method 2, l over every disk"
        };
        let sampled = |k: usize| {
            p.profile
                .counts
                .get(k)
                .is_some_and(|&n| n >= FIGFANDS_MIN_RUNS)
        };
        let points: Vec<(f64, f64)> = profile_points(&p.profile, &p.profile.f)
            .into_iter()
            .enumerate()
            .map(|(k, (l, f))| (l, if sampled(k) { f } else { f64::NAN }))
            .collect();
        for panel in &mut panels {
            let mut series = Series::new(
                Some(label.into()),
                colors[c % colors.len()],
                if census.distance_without_rattlers {
                    Mark::Dashed
                } else {
                    Mark::Line
                },
                points.clone(),
            );
            series.errors = p.profile.f_err.clone();
            panel.series.push(series);
        }
    }
    let mut shells: Vec<_> = method1.shells.iter().collect();
    shells.sort_by(|a, b| a.l.total_cmp(&b.l));
    for panel in &mut panels {
        let mut series = Series::new(
            Some(format!("Method 1 ({} points a shell)", shells[0].points)),
            RED,
            Mark::Circles,
            shells.iter().map(|s| (s.l, s.f)).collect(),
        );
        series.errors = shells.iter().map(|s| s.f_err).collect();
        panel.series.push(series);
        if let Some(lc) = method1.l_c {
            panel.vlines.push((lc, RED));
        }
        panel.legend = Some(SeriesLabelPosition::LowerLeft);
        panel.note_if_empty("no bin or shell with a positive fₙ");
    }
    let hold: Vec<f64> = panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| &s.points))
        .filter(|&&(x, y)| shows(x, true) && shows(y, true))
        .map(|p| p.0)
        .collect();
    for panel in &mut panels {
        panel.x_hold = hold.clone();
    }
    let [top, bottom] = &panels;
    render_pair(
        path,
        METHODS_SIZE,
        Split::Above(METHODS_SIZE.1 / 2),
        top,
        bottom,
    )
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
            log_errors: None,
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
}
