//! `basins`: basins of attraction of mechanically stable packings of
//! frictionless disks (Ashwin, Blawzdziewicz, O'Hern, Shattuck).
//!
//! The modules are layers; each imports only those listed before it:
//!
//! 1. [`model`]: the physics and the CPU reference (system, protocol and its
//!    precisions, finder, saddle resolution, symmetries, classification).
//! 2. [`engine`]: the [`engine::Engine`] trait and the CPU engine.
//! 3. [`paint`]: the palette and the CPU painter (twin of `shaders/paint.wgsl`).
//! 4. [`gpu`]: the wgpu engine and painter (implements the two traits above).
//! 5. [`scene`]: scene files (system, protocol, slice, view) through serde.
//! 6. [`backend`]: the one place that names both engines and picks one.
//! 7. [`study`]: maps, censuses, basin analysis, accuracy, benchmarks:
//!    they run an engine and return data.
//! 8. [`render`]: legends and the map figure; [`plots`]: the paper's figures.
//! 9. `explore` (feature `explorer`): the interactive window.
//!
//! The binary (`src/bin/basins`) parses, calls one function of this library
//! per command, and prints. [`error`], [`choice`] and [`output`] (checked,
//! atomic output files) are used by every layer.

pub mod backend;
pub mod choice;
pub mod engine;
pub mod error;
#[cfg(feature = "explorer")]
pub mod explore;
pub mod gpu;
pub mod model;
pub mod output;
pub mod paint;
pub mod plots;
pub mod render;
pub mod scene;
pub mod study;

pub use choice::Choice;
pub use error::{BasinsError, Result};
