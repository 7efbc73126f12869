//! The model: system, protocol, CPU packing finder and classification.
//! Nothing here knows of GPUs or windows.

pub mod classify;
pub mod contact;
pub mod descent;
pub mod effects;
pub mod finder;
pub mod finish;
pub mod fire;
pub mod lanes;
pub mod nudge;
pub mod outcome;
pub mod precision;
pub mod protocol;
pub mod relax;
pub mod saddle;
pub mod sampling;
pub mod seeds;
pub mod symmetry;
pub mod system;

pub use effects::{Effect, Effects};
pub use finder::find_packing;
pub use outcome::{RunResult, Status};
pub use precision::{F32Protocol, Precision};
pub use protocol::{Preset, Protocol, ProtocolEdit};
pub use relax::FinderOptions;
pub use system::{Sizes, System};
