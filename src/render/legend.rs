//! Legends: what each colour of a painted map means, with a kind that says
//! what the entry stands for (so that no caller reads meaning from text).
//! [`paint_input`] builds the painter's input and the legend together, for
//! `basins map` and the explorer alike.

use crate::model::RunResult;
use crate::model::classify::{Catalogue, Outcome};
use crate::paint::{self, ColorMode, Palette, PixelField};
use crate::scene::Scene;
use crate::study::map::PixelRecord;

/// What a legend entry stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegendKind {
    /// Microstate `id` of the catalogue (of distinct packing `packing`).
    Microstate { id: usize, packing: usize },
    /// Distinct packing `k` of the catalogue.
    Packing(usize),
    /// Final states with this many rattlers.
    Rattlers(usize),
    /// A point of the scalar colour ramp (phi_J or MD steps).
    Ramp,
    /// Jammed on a saddle: classified `unstable`.
    Unstable,
    /// The run failed (relax-failed, stalled, overflow, non-finite).
    Failed,
    /// Not computed (interrupted or still to come).
    NotRun,
    /// The hatch over undetermined pixels (an overlay, not a colour).
    Undetermined,
    /// A class of a diff of two maps.
    Diff(crate::study::diff::DiffClass),
}

impl LegendKind {
    /// Entries for what did not become an MS packing.
    pub fn is_special(self) -> bool {
        matches!(
            self,
            LegendKind::Unstable | LegendKind::Failed | LegendKind::NotRun
        )
    }
}

/// One line of a legend.
#[derive(Clone, Debug, PartialEq)]
pub struct LegendEntry {
    pub color: [u8; 4],
    pub text: String,
    pub kind: LegendKind,
    /// Index (into the pixels the legend was built from) of a pixel that
    /// shows this entry, for a thumbnail of its final state.
    pub example: Option<usize>,
}

/// The legend line of the hatch over undetermined pixels (`basins map`'s
/// PNG and the explorer).
pub fn hatch_text(undetermined: usize, judged: usize) -> String {
    format!(
        "hatched: undetermined {:.1}% ({undetermined} of {judged})",
        100.0 * undetermined as f64 / judged.max(1) as f64
    )
}

/// The swatch of the hatch's legend line.
pub const HATCH_INK: [u8; 4] = [20, 20, 20, 255];

/// Colour of microstate `id` of `catalogue` in Fig. 2's scheme.
pub fn microstate_color(catalogue: &Catalogue, id: usize, darken_rattlers: bool) -> [u8; 4] {
    let m = catalogue.microstates[id];
    let packing = &catalogue.packings[m.packing];
    let perms = catalogue.system().label_permutations();
    let n_perm = if perms <= 24.0 {
        perms as usize
    } else {
        packing.permutations.len()
    };
    let mut c = paint::microstate_color(
        m.packing,
        catalogue.packings.len(),
        m.polarization,
        packing.polarizations.len(),
        m.permutation,
        n_perm,
    );
    if darken_rattlers && packing.n_rattlers > 0 {
        for ch in &mut c[..3] {
            *ch = (*ch as f32 * 0.55) as u8;
        }
    }
    c
}

/// How legends name microstate `id`: `P0 pol 2 perm 4` (packing,
/// polarization, permutation by number).
pub fn microstate_name(catalogue: &Catalogue, id: usize) -> String {
    let m = catalogue.microstates[id];
    format!(
        "P{} pol {} perm {}",
        m.packing, m.polarization, m.permutation
    )
}

/// Build the painter's input of any set of pixels (maps and the explorer share it).
pub fn paint_input(
    scene: &Scene,
    catalogue: &Catalogue,
    pixels: &[PixelRecord],
    mode: ColorMode,
) -> (PixelField, Palette, Vec<LegendEntry>) {
    let count = |pred: &dyn Fn(&PixelRecord) -> bool| pixels.iter().filter(|p| pred(p)).count();
    let total = pixels.iter().filter(|p| p.run.is_some()).count().max(1) as f64;
    let share = |k: usize| format!("{:.1}%", 100.0 * k as f64 / total);
    let special_label = |p: &PixelRecord| match (&p.run, p.outcome) {
        (None, _) => Some(paint::LABEL_NOT_RUN),
        (Some(_), Outcome::Unstable) => Some(paint::LABEL_UNSTABLE),
        (Some(_), Outcome::NotJammed) => Some(paint::LABEL_FAILED),
        _ => None,
    };
    let mark = scene.view.mark_rattlers;
    let mut categories: Vec<[u8; 4]> = Vec::new();
    let mut legend: Vec<LegendEntry> = Vec::new();
    let mut labels = Vec::with_capacity(pixels.len());
    let mut values = vec![0f32; pixels.len()];
    let mut range = [0f32, 1f32];
    match mode {
        ColorMode::Microstate => {
            for id in 0..catalogue.microstates.len() {
                categories.push(microstate_color(catalogue, id, mark));
                let m = catalogue.microstates[id];
                let shows =
                    |p: &PixelRecord| matches!(p.outcome, Outcome::Stable { id: i, .. } if i == id);
                let k = count(&shows);
                if k > 0 {
                    let rattlers = catalogue.packings[m.packing].n_rattlers;
                    legend.push(LegendEntry {
                        color: *categories.last().unwrap(),
                        text: format!(
                            "{}{}  {}",
                            microstate_name(catalogue, id),
                            if rattlers > 0 {
                                format!(" ({rattlers}r)")
                            } else {
                                String::new()
                            },
                            share(k)
                        ),
                        kind: LegendKind::Microstate {
                            id,
                            packing: m.packing,
                        },
                        example: pixels.iter().position(shows),
                    });
                }
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| match p.outcome {
                    Outcome::Stable { id, .. } => paint::LABEL_FIRST_CATEGORY + id as u32,
                    _ => unreachable!(),
                }));
            }
        }
        ColorMode::Packing => {
            let n = catalogue.packings.len();
            for k in 0..n {
                categories.push(paint::packing_color(k));
                let shows = |p: &PixelRecord| matches!(p.outcome, Outcome::Stable { microstate, .. } if microstate.packing == k);
                let c = count(&shows);
                if c > 0 {
                    legend.push(LegendEntry {
                        color: categories[k],
                        text: format!(
                            "packing {k}  phi_J {:.6}  {}r  {}",
                            catalogue.packings[k].phi_j,
                            catalogue.packings[k].n_rattlers,
                            share(c)
                        ),
                        kind: LegendKind::Packing(k),
                        example: pixels.iter().position(shows),
                    });
                }
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| match p.outcome {
                    Outcome::Stable { microstate, .. } => {
                        paint::LABEL_FIRST_CATEGORY + microstate.packing as u32
                    }
                    _ => unreachable!(),
                }));
            }
        }
        ColorMode::Rattlers => {
            let max = pixels
                .iter()
                .filter_map(|p| p.n_rattlers)
                .max()
                .unwrap_or(0);
            for k in 0..=max {
                let t = if max == 0 { 0.0 } else { k as f64 / max as f64 };
                categories.push(paint::hsv(0.6 - 0.6 * t, 0.8, 0.95));
                let shows = |p: &PixelRecord| {
                    matches!(p.outcome, Outcome::Stable { .. }) && p.n_rattlers == Some(k)
                };
                let c = count(&shows);
                legend.push(LegendEntry {
                    color: categories[k],
                    text: format!("{k} rattlers  {}", share(c)),
                    kind: LegendKind::Rattlers(k),
                    example: pixels.iter().position(shows),
                });
            }
            for p in pixels {
                labels.push(special_label(p).unwrap_or_else(|| {
                    paint::LABEL_FIRST_CATEGORY + p.n_rattlers.unwrap_or(0) as u32
                }));
            }
        }
        ColorMode::Phi | ColorMode::Steps => {
            let value = |r: &RunResult| -> f32 {
                if mode == ColorMode::Phi {
                    r.phi as f32
                } else {
                    (r.md_steps.max(1) as f64).log10() as f32
                }
            };
            let finite: Vec<f32> = pixels
                .iter()
                .filter(|p| {
                    mode == ColorMode::Steps
                        || matches!(p.outcome, Outcome::Stable { .. } | Outcome::Unstable)
                })
                .filter_map(|p| p.run.as_ref().map(value))
                .collect();
            if let (Some(lo), Some(hi)) = (
                finite.iter().copied().reduce(f32::min),
                finite.iter().copied().reduce(f32::max),
            ) {
                range = [lo, hi];
            }
            for (k, p) in pixels.iter().enumerate() {
                let special = if mode == ColorMode::Steps {
                    p.run.is_none().then_some(paint::LABEL_NOT_RUN)
                } else {
                    special_label(p).filter(|&l| l != paint::LABEL_UNSTABLE)
                };
                match special {
                    Some(l) => labels.push(l),
                    None => {
                        labels.push(paint::LABEL_SCALAR);
                        values[k] = value(p.run.as_ref().unwrap());
                    }
                }
            }
            let ramp = paint::ramp();
            let (name, fmt): (&str, Box<dyn Fn(f32) -> String>) = if mode == ColorMode::Phi {
                ("phi_J", Box::new(|v| format!("{v:.6}")))
            } else {
                (
                    "MD steps",
                    Box::new(|v| format!("{:.2e}", 10f64.powf(v as f64))),
                )
            };
            legend.push(LegendEntry {
                color: ramp[0],
                text: format!("{name} {}", fmt(range[0])),
                kind: LegendKind::Ramp,
                example: None,
            });
            legend.push(LegendEntry {
                color: ramp[paint::RAMP_LEN / 2],
                text: format!("{name} {}", fmt(0.5 * (range[0] + range[1]))),
                kind: LegendKind::Ramp,
                example: None,
            });
            legend.push(LegendEntry {
                color: ramp[paint::RAMP_LEN - 1],
                text: format!("{name} {}", fmt(range[1])),
                kind: LegendKind::Ramp,
                example: None,
            });
        }
    }
    let unstable = count(&|p| p.run.is_some() && p.outcome == Outcome::Unstable);
    let failed = count(&|p| p.run.is_some() && p.outcome == Outcome::NotJammed);
    let not_run = count(&|p| p.run.is_none());
    if mode != ColorMode::Steps {
        if unstable > 0 || mode != ColorMode::Phi {
            legend.push(LegendEntry {
                color: paint::COLOR_UNSTABLE,
                text: format!("unstable (saddle)  {unstable}"),
                kind: LegendKind::Unstable,
                example: None,
            });
        }
        legend.push(LegendEntry {
            color: paint::COLOR_FAILED,
            text: format!("failed  {failed}"),
            kind: LegendKind::Failed,
            example: None,
        });
    }
    if not_run > 0 {
        legend.push(LegendEntry {
            color: paint::COLOR_NOT_RUN,
            text: format!("not run  {not_run}"),
            kind: LegendKind::NotRun,
            example: None,
        });
    }
    let field = PixelField {
        width: scene.slice.width,
        height: scene.slice.height,
        labels,
        values,
        range,
    };
    (field, paint::palette_with(&categories), legend)
}
