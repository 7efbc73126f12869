//! Pictures of study results: legends and the map figure. Painting pixels is
//! [`crate::paint`]'s (CPU) or [`crate::gpu::paint`]'s (GPU) job; this layer
//! arranges painted maps with text, axes and legends.

pub mod figure;
pub mod legend;
pub mod series;

pub use legend::{LegendEntry, LegendKind, paint_input};
