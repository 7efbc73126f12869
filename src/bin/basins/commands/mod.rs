//! One file per command: its flags, then one call into the library and the
//! printing of what came back.

pub mod accuracy;
pub mod bench;
pub mod catalogue;
pub mod census;
pub mod continuation;
pub mod diff;
pub mod explore;
pub mod figures;
pub mod map;
pub mod measure;
pub mod neighbours;
pub mod profile;
pub mod protocol;
pub mod richness;
