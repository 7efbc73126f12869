//! Figures of the paper's analysis, as PNG files: the basin profiles `f_n(l)`
//! and `S_n(l)` (Fig. figfands), core volume against probability (Fig. 4), the
//! collapse of `S_n` (Fig. 3), the average profile against `N` and against the
//! damping (Figs. sn and 5), a gallery of the distinct packings (the
//! galleries of Figs. 3/4), the rattler positions of one packing and its
//! Methods 1 and 2 side by side (the paper's appendix); also the Pareto plot
//! of an accuracy table and a census's accumulation curve.
//!
//! Figures are drawn with plotters into memory and written in one go, so a
//! failed drawing leaves no half-written file. Values a log axis cannot show
//! (zero counts, NaN, negatives) are dropped, never passed to `log`; input
//! with nothing to draw at all is an error.
//!
//! `kit` is the toolkit the figures share (panels, axes, colours, legends);
//! `paper` holds the paper's figures, `gallery` the packings drawn to
//! scale and `pareto` the accuracy plot. The plots read what `study`
//! produces and never run an engine themselves.

mod accumulation;
mod determinacy;
mod gallery;
mod kit;
mod paper;
mod pareto;
mod rattlers;

pub use accumulation::{ACCUMULATION_SIZE, accumulation};
pub use determinacy::{SWEEP_SIZE, UNCERTAINTY_SIZE, determinacy_sweep, uncertainty};
pub use gallery::{
    GALLERY_CAPTION, GALLERY_COLUMNS, GALLERY_HEADER, GALLERY_MAX_TILES, GALLERY_TILE, gallery,
};
pub use kit::log_points;
pub use paper::{
    FIG4_PAPER_SLOPES, FIG4_SIZE, FIGFANDS_SIZE, GammaLaws, METHODS_SIZE, PANELS_SIZE,
    ReferenceLaws, fig3, fig4, fig5, figfands, methods_with_rattlers, sn,
};
pub use pareto::{PARETO_SIZE, pareto};
pub use rattlers::{RATTLERS_SIZE, rattler_positions};
