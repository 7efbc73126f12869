//! `basins`: basins of attraction of mechanically stable packings of
//! frictionless disks (Ashwin, Blawzdziewicz, O'Hern, Shattuck).
//!
//! Layers: [`model`] (physics, CPU reference, classification) knows nothing of
//! GPUs or windows; [`engine`] runs batches of trajectories on a backend;
//! [`scene`], [`map`] and [`census`] are the library API the CLI is a shell over.

pub mod accuracy;
pub mod analysis;
pub mod bench;
pub mod census;
pub mod engine;
pub mod error;
pub mod explore;
pub mod figure;
pub mod gpu;
pub mod map;
pub mod model;
pub mod paint;
pub mod plots;
pub mod scene;

pub use error::{BasinsError, Result};
