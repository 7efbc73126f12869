//! How the explorer runs: its options (the flags of `basins explore`) and
//! the engine they choose. Below the window ([`super::app`]) and the entry
//! point ([`super::run`]), which both read them.

use std::path::PathBuf;
use std::sync::Arc;

use crate::backend::{BackendChoice, EngineRequest};
use crate::engine::Engine;
use crate::error::BasinsError;
use crate::gpu::GpuContext;
use crate::model::Precision;
use crate::study::refine::Refine;

/// How the explorer runs (the flags of `basins explore`).
#[derive(Clone, Debug)]
pub struct ExploreOptions {
    pub backend: BackendChoice,
    pub threads: Option<usize>,
    pub precision: Precision,
    /// Save a screenshot of the window here once the map is finished (or
    /// `exit_after` has passed), then quit.
    pub screenshot: Option<PathBuf>,
    /// Quit after this many seconds.
    pub exit_after: Option<f64>,
    /// Print frame-time statistics at exit.
    pub frame_stats: bool,
    /// Start with the pixels whose final state has rattlers dotted.
    pub dot_rattlers: bool,
    /// Start with the rattler view on: the first packing found that has
    /// rattlers is shown with the rattler positions of all its pixels.
    pub rattler_view: bool,
    /// Start by replaying this pixel (column, row).
    pub replay: Option<[u32; 2]>,
    /// Once the first map is finished, pin it and recompute at this damping:
    /// the changed pixels show over the new map (a scripted "pin, change
    /// the damping").
    pub compare_b_tilde: Option<f64>,
    /// Compute this protocol series (`FIELD=V1,V2,...`, as `basins continue
    /// --vary`) of the first scene and play it.
    pub series: Option<String>,
    /// Full or boundary-only refinement (the explorer's default: boundary).
    pub refine: Refine,
}

impl Default for ExploreOptions {
    fn default() -> Self {
        ExploreOptions {
            backend: BackendChoice::default(),
            threads: None,
            precision: Precision::default(),
            screenshot: None,
            exit_after: None,
            frame_stats: false,
            dot_rattlers: false,
            rattler_view: false,
            replay: None,
            compare_b_tilde: None,
            series: None,
            refine: Refine::Boundary,
        }
    }
}

/// An engine for the explorer's worker, the pixels per chunk that suit it,
/// and a note when the backend choice was not taken literally.
pub struct ChosenEngine {
    pub engine: Box<dyn Engine + Send>,
    pub chunk: usize,
    pub note: Option<String>,
}

/// Where a map's chunks run, for [`chunk_pixels`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChunkPlace {
    /// The CPU engine on this many threads (one engine batch a chunk).
    CpuThreads(usize),
    /// One browser Web Worker (one CPU thread; the pool keeps every worker
    /// busy with chunks of its own).
    WebWorker,
    /// The GPU engine; `awaited`: every readback is awaited and the f64
    /// finish crosses to the Web Workers (a browser).
    Gpu { software: bool, awaited: bool },
}

/// Pixels per chunk, for every front end: the one table.
///
/// - The CPU engine: 256 pixels per thread. Each chunk is one engine
///   batch, and a batch ends with lanes idle while its last trajectories
///   finish; at 64 per thread those tails made the 128 x 128 Fig. 2 map
///   take 1.3x as long as `basins map`. An edit cancels a chunk at once, so
///   the size only sets how often results stream back (about once a second
///   for N = 3 under `quick` on two cores).
/// - A Web Worker: at most 64 pixels, and each round split evenly over the
///   workers ([`super::session::Executor::parallelism`]), which share no
///   queue. A chunk is one call into the engine, and the browser moves a
///   function to optimised code only between calls, so a first chunk of a
///   whole round ran in baseline code (docs/web.md). An edit replaces a
///   busy worker rather than waiting for it.
/// - A hardware GPU: 16,384 pixels natively (enough trajectories to fill
///   it), 1,024 in a browser (each chunk's end states wait for the
///   workers' f64 finish).
/// - A software GPU adapter: 256, where 1,024 made the first pixel of the
///   64 x 64 Fig. 2 map wait 160 s on SwiftShader.
pub fn chunk_pixels(place: ChunkPlace) -> usize {
    match place {
        ChunkPlace::CpuThreads(threads) => 256 * threads.max(1),
        ChunkPlace::WebWorker => 64,
        ChunkPlace::Gpu { software: true, .. } => 256,
        ChunkPlace::Gpu { awaited: false, .. } => 16_384,
        ChunkPlace::Gpu { awaited: true, .. } => 1024,
    }
}

/// CPU engine threads when none are asked for: every core. The window
/// stays responsive anyway: the engine's threads run at the OS's normal
/// priority in chunks of a few pixels per thread, and the UI thread needs
/// a few ms per frame (frame times with compute on every core:
/// `basins explore --frame-stats`, docs/explorer.md).
pub fn default_cpu_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The explorer's engine: [`crate::backend::select`]'s one rule on egui's
/// device (`shared`, when the window renders with wgpu), with the CPU
/// engine on every core, and the chunk size that suits the engine.
pub fn choose_engine(
    backend: BackendChoice,
    threads: Option<usize>,
    precision: Precision,
    shared: Option<&Arc<GpuContext>>,
) -> Result<ChosenEngine, BasinsError> {
    let threads = threads.unwrap_or_else(default_cpu_threads);
    let selected = crate::backend::select(&EngineRequest {
        backend,
        threads: Some(threads),
        precision,
        device: shared.cloned(),
        ..Default::default()
    })?;
    let chunk = match &selected.gpu {
        None => chunk_pixels(ChunkPlace::CpuThreads(threads)),
        Some(ctx) => chunk_pixels(ChunkPlace::Gpu {
            software: ctx.is_cpu(),
            awaited: false,
        }),
    };
    Ok(ChosenEngine {
        engine: selected.engine,
        chunk,
        note: selected.note,
    })
}
