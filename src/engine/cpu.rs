//! The CPU reference engine: one [`Finder`] per trajectory, rayon across
//! them, and by default several trajectories per core in SIMD lanes
//! ([`super::simd`]) or, from N = 16, one trajectory's listed pairs side by
//! side in them ([`pairs_in_lanes`]), bitwise the same results.
//!
//! Deterministic: every trajectory is computed in a fixed order of
//! operations, so the results are bit-identical whatever the thread count,
//! the lane kind or the order in which lanes take starts.

use rayon::prelude::*;

use super::lanes::LaneKind;
use super::{Batch, Control, Engine, simd};
use crate::model::FinderOptions;
use crate::model::RunResult;
use crate::model::contact::NEIGHBOUR_LIST_MIN_N;
use crate::model::finder::Finder;

/// How the CPU engine runs the trajectories of one core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lanes {
    /// One trajectory at a time, the scalar finder.
    Scalar,
    /// One trajectory per lane of these vectors up to N = 15
    /// ([`simd::runs_n`]); from the neighbour list's N on, one trajectory
    /// at a time with its listed pairs side by side in the lanes.
    Simd(LaneKind),
}

impl Default for Lanes {
    /// The widest vectors this CPU has.
    fn default() -> Self {
        Lanes::Simd(LaneKind::detect())
    }
}

impl Lanes {
    pub fn name(self) -> &'static str {
        match self {
            Lanes::Scalar => "scalar",
            Lanes::Simd(kind) => kind.name(),
        }
    }
}

/// The lanes a user asks for by name (`--cpu-lanes`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum CpuLanes {
    /// The widest this CPU has.
    #[default]
    Auto,
    Scalar,
    Avx,
    Sse2,
    Simd128,
    Portable,
}

impl crate::Choice for CpuLanes {
    const ALL: &'static [Self] = &[
        CpuLanes::Auto,
        CpuLanes::Scalar,
        CpuLanes::Avx,
        CpuLanes::Sse2,
        CpuLanes::Simd128,
        CpuLanes::Portable,
    ];
    fn name(self) -> &'static str {
        match self {
            CpuLanes::Auto => "auto",
            CpuLanes::Scalar => "scalar",
            CpuLanes::Avx => "avx",
            CpuLanes::Sse2 => "sse2",
            CpuLanes::Simd128 => "simd128",
            CpuLanes::Portable => "portable",
        }
    }
    fn help(self) -> &'static str {
        match self {
            CpuLanes::Auto => "the widest SIMD lanes this CPU has",
            CpuLanes::Scalar => {
                "one trajectory per core (the reference the lanes equal bit for bit)"
            }
            CpuLanes::Avx => {
                "4 trajectories per core in AVX f64x4 lanes, from N = 16 four listed pairs of one (x86-64 with AVX)"
            }
            CpuLanes::Sse2 => {
                "2 trajectories per core in SSE2 f64x2 lanes, from N = 16 two listed pairs of one (any x86-64)"
            }
            CpuLanes::Simd128 => {
                "2 trajectories per core in wasm f64x2 lanes, from N = 16 two listed pairs of one (a browser; wasm32 with simd128)"
            }
            CpuLanes::Portable => {
                "4 trajectories per core in plain arrays, from N = 16 four listed pairs of one (any CPU)"
            }
        }
    }
}

impl CpuLanes {
    /// The lanes to run, or why this CPU cannot.
    pub fn resolve(self) -> crate::Result<Lanes> {
        let kind = match self {
            CpuLanes::Auto => return Ok(Lanes::default()),
            CpuLanes::Scalar => return Ok(Lanes::Scalar),
            CpuLanes::Avx => LaneKind::Avx,
            CpuLanes::Sse2 => LaneKind::Sse2,
            CpuLanes::Simd128 => LaneKind::Simd128,
            CpuLanes::Portable => LaneKind::Portable,
        };
        if !kind.is_available() {
            return Err(crate::BasinsError::invalid(format!(
                "--cpu-lanes {}: this CPU cannot run {} lanes (try auto)",
                crate::Choice::name(self),
                kind.name()
            )));
        }
        Ok(Lanes::Simd(kind))
    }
}

#[derive(Clone, Debug, Default)]
pub struct CpuEngine {
    pub options: FinderOptions,
    /// Threads to use; `None` for rayon's global pool.
    pub threads: Option<usize>,
    pub lanes: Lanes,
}

/// Whether `n` disks run one trajectory at a time with the neighbour list's
/// pairs side by side in SIMD lanes (where the lanes do not take a
/// trajectory each): from [`NEIGHBOUR_LIST_MIN_N`], with the list on.
pub fn pairs_in_lanes(n: usize, options: FinderOptions) -> bool {
    options.neighbour_list && n >= NEIGHBOUR_LIST_MIN_N
}

/// MD steps between cancellation checks of one trajectory.
const CANCEL_CHECK_STEPS: u64 = 1 << 22;

impl CpuEngine {
    /// The scalar finder on every core (the reference the lanes are held to).
    pub fn scalar(threads: Option<usize>) -> CpuEngine {
        CpuEngine {
            threads,
            lanes: Lanes::Scalar,
            ..Default::default()
        }
    }

    /// The lanes this engine runs `n` disks with: a trajectory per lane up
    /// to N = 15 ([`simd::runs_n`]), one trajectory's listed pairs side by
    /// side from the neighbour list's N on ([`pairs_in_lanes`]).
    pub fn lanes_for(&self, n: usize) -> Lanes {
        match self.lanes {
            Lanes::Simd(kind)
                if kind.is_available()
                    && (simd::runs_n(n, self.options) || pairs_in_lanes(n, self.options)) =>
            {
                Lanes::Simd(kind)
            }
            _ => Lanes::Scalar,
        }
    }

    /// The finder options of `n` disks: the listed pairs in this engine's
    /// lanes where [`pairs_in_lanes`] says so.
    pub fn finder_options(&self, n: usize) -> FinderOptions {
        match self.lanes_for(n) {
            Lanes::Simd(kind) if pairs_in_lanes(n, self.options) => FinderOptions {
                pair_lanes: Some(kind),
                ..self.options
            },
            _ => self.options,
        }
    }

    fn run_all(&self, batch: &Batch, control: &Control) -> Vec<Option<RunResult>> {
        let n = batch.system.n();
        if let Lanes::Simd(kind) = self.lanes_for(n)
            && simd::runs_n(n, self.options)
        {
            return simd::run_batch(kind, self.options, batch, control);
        }
        let options = self.finder_options(n);
        (0..batch.len())
            .into_par_iter()
            .map(|k| {
                let mut finder = Finder::with_options(
                    batch.system,
                    batch.protocol,
                    batch.initial_of(k),
                    options,
                );
                while finder.status() == crate::model::Status::Running {
                    if control.cancelled() {
                        return None;
                    }
                    finder.advance(CANCEL_CHECK_STEPS);
                }
                let result = crate::model::saddle::resolve(
                    batch.system,
                    batch.protocol,
                    options,
                    batch.initial_of(k),
                    finder.result(),
                );
                (control.progress)(1);
                Some(result)
            })
            .collect()
    }
}

impl Engine for CpuEngine {
    fn describe(&self) -> String {
        let threads = self.threads.unwrap_or_else(rayon::current_num_threads);
        format!("cpu (rayon, {threads} threads, f64, {})", self.lanes.name())
    }

    fn run(&self, batch: &Batch, control: &Control) -> crate::Result<Vec<Option<RunResult>>> {
        if let Lanes::Simd(kind) = self.lanes
            && !kind.is_available()
        {
            return Err(crate::BasinsError::invalid(format!(
                "this CPU cannot run {} lanes",
                kind.name()
            )));
        }
        match self.threads {
            Some(t) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| {
                        crate::BasinsError::invalid(format!("cannot start {t} CPU threads: {e}"))
                    })?;
                Ok(pool.install(|| self.run_all(batch, control)))
            }
            None => Ok(self.run_all(batch, control)),
        }
    }
}
