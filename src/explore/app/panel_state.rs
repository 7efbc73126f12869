//! The panels' own state that the app holds between frames: what the
//! inspector shows, the legend's rows, the determinacy view, the protocol series. Apart from the
//! panels (which draw it and extend the app), so that the app's struct
//! needs nothing of theirs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;

use eframe::egui;
use web_time::Instant;

use crate::explore::background::SeriesFrames;
use crate::model::classify::Analysis;
use crate::model::protocol::fields::FIELDS;
use crate::study::determinacy::Share;
use crate::study::diff::{DiffSide, MapDiff};
use crate::study::map::PixelRecord;
use crate::study::measures::{BasinEntropy, UncertaintyReport};

/// What the inspector shows of one pixel.
pub(super) struct Inspected {
    pub(super) pixel: (u32, u32),
    pub(super) record: PixelRecord,
    pub(super) analysis: Option<Analysis>,
}

/// A legend line, rebuilt when the pixels change.
pub(super) struct LegendRow {
    pub(super) color: [u8; 4],
    pub(super) text: String,
    /// A finished pixel's final state to draw as a thumbnail.
    pub(super) thumb: Option<(Vec<f64>, f64, Analysis)>,
    /// The packing this row is (microstate and packing modes).
    pub(super) packing: Option<usize>,
}

/// The uncertainty study of the current scene, on a thread of its own.
pub(super) struct MeasureJob {
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) done: Arc<AtomicUsize>,
    pub(super) total: usize,
    pub(super) rx: Receiver<Result<UncertaintyReport, String>>,
}

impl Drop for MeasureJob {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// What the determinacy view holds between frames.
pub(super) struct DeterminacyView {
    /// Hatch undetermined pixels on the map.
    pub hatch: bool,
    /// The pinned map and the scene it was made with.
    pub(super) pinned: Option<(DiffSide, String)>,
    pub(super) diff: Option<MapDiff>,
    pub(super) entropy: Option<BasinEntropy>,
    pub(super) undetermined: Option<Share>,
    pub(super) job: Option<MeasureJob>,
    pub(super) measured: Option<Result<UncertaintyReport, String>>,
}

impl DeterminacyView {
    /// An alpha study is running (the UI keeps repainting for its progress).
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }
}

impl Default for DeterminacyView {
    fn default() -> Self {
        DeterminacyView {
            hatch: true,
            pinned: None,
            diff: None,
            entropy: None,
            undetermined: None,
            job: None,
            measured: None,
        }
    }
}

/// The values a new series starts with: Fig. 2's dampings.
pub const DEFAULT_SERIES: &str = "b_tilde=0.01,0.1,1,10";

/// The panel's state.
pub struct SeriesView {
    /// The field (index into [`FIELDS`]) and values being edited.
    pub(super) field: usize,
    pub(super) values: String,
    pub(super) job: Option<SeriesJob>,
    pub(super) player: Option<Player>,
    pub(super) error: Option<String>,
}

impl Default for SeriesView {
    fn default() -> Self {
        let (field, values) = DEFAULT_SERIES.split_once('=').expect("FIELD=VALUES");
        SeriesView {
            field: FIELDS.iter().position(|f| f.name == field).unwrap_or(0),
            values: values.into(),
            job: None,
            player: None,
            error: None,
        }
    }
}

impl SeriesView {
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Frames computed, if any (tests and the page's contract).
    pub fn frames(&self) -> usize {
        self.player.as_ref().map_or(0, |p| p.textures.len())
    }

    /// The frame shown.
    pub fn current(&self) -> Option<usize> {
        self.player.as_ref().map(|p| p.current)
    }
}

pub(super) struct SeriesJob {
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) done: Arc<AtomicUsize>,
    pub(super) total: usize,
    pub(super) rx: Receiver<Result<SeriesFrames, String>>,
}

pub(super) struct Player {
    pub(super) labels: Vec<String>,
    pub(super) tipping: Vec<String>,
    pub(super) size: [usize; 2],
    pub(super) textures: Vec<egui::TextureHandle>,
    /// The RGBA of every frame, as computed (what a test compares).
    pub(super) rgba: Vec<Vec<u8>>,
    pub(super) current: usize,
    pub(super) playing: bool,
    pub(super) shown_at: Instant,
    pub(super) open: bool,
}

/// A background job's progress bar with its cancel button; true when
/// cancel was clicked (the determinacy and series panels share it).
pub(super) fn progress_with_cancel(
    ui: &mut egui::Ui,
    done: &AtomicUsize,
    total: usize,
    text: &str,
) -> bool {
    ui.horizontal(|ui| {
        let f = done.load(Ordering::Relaxed) as f32 / total.max(1) as f32;
        ui.add(
            egui::ProgressBar::new(f.min(1.0))
                .desired_width(180.0)
                .text(text),
        );
        ui.button("cancel").clicked()
    })
    .inner
}
