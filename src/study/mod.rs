//! Studies: each runs batches on a [`crate::engine::Engine`] and returns data
//! (tables, reports, records). None draws or prints.
//!
//! - [`map`]: microstate basin maps (Fig. 2), CSV; [`columns`]: the CSV's
//!   columns, one table for the writer, Python and the docs.
//! - [`census`]: random starts, resumable records, Table I reports, sweeps.
//! - [`analysis`]: basin profiles (Methods 1 and 2), Gamma fits, volumes.
//! - [`accuracy`]: every protocol knob against the reference; [`budget`]:
//!   the shipped table as the error budget that maps and censuses state.
//! - [`bench`]: throughput of the engines side by side.
//! - [`determinacy`]: starts run beside their nudged copies; [`measures`]:
//!   boundary fraction, basin entropies, uncertainty exponent; [`diff`]:
//!   two maps of one slice compared without labels.
//! - [`neighbours`]: the neighbour search, packing to packing across basin edges.
//! - [`rattlers`]: the runs of one packing carried into its reference frame.
//! - [`records`]: the JSON-lines files censuses and maps append to and resume from.
//! - [`richness`], [`estimators`]: how many packings exist beyond those seen.
//! - [`continuation`]: a map or census run at every value of one protocol
//!   field under one catalogue; basin fractions and tipping matrices.

pub mod accuracy;
pub mod analysis;
pub mod bench;
pub mod budget;
pub mod census;
pub mod columns;
pub mod continuation;
pub mod determinacy;
pub mod diff;
pub mod estimators;
pub mod map;
pub mod measures;
pub mod neighbours;
pub mod pixel;
pub mod rattlers;
pub mod records;
pub mod refine;
pub mod richness;
