//! One-off jobs of the explorer (a pixel's replay, the determinacy panel's
//! uncertainty study), beside the map's chunks. A job is plain data
//! ([`Task`]) so that it can cross to a browser's Web Worker: the page's
//! own thread never computes. Natively it runs on a thread of its own.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use crate::engine::Control;
use crate::model::{Protocol, System};
use crate::scene::Scene;
use crate::study::measures::{UncertaintyReport, uncertainty};

use super::replay::{Replay, record};
use crate::study::continuation::{SeriesRun, Vary, compute_map_series};

/// A one-off job.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum Task {
    /// Record a pixel's trajectory ([`record`]).
    Replay {
        system: System,
        protocol: Protocol,
        initial: Vec<f64>,
        frames: usize,
    },
    /// The uncertainty exponent of a scene's slice ([`uncertainty`]) on a
    /// CPU engine of its own (the map's executor keeps its engine).
    Uncertainty {
        /// The scene's text ([`Scene::to_toml`], which parses back to the
        /// same scene).
        scene_toml: String,
        eps: Vec<f64>,
        directions: usize,
        box_side: u32,
        /// CPU engine threads (`None`: every core; one in a Web Worker).
        threads: Option<usize>,
    },
    /// The scene's map at every value of one protocol field under one
    /// catalogue ([`crate::study::continuation`]), drawn as the movie's
    /// frames: computed once, replayed by the play control.
    Series {
        scene_toml: String,
        /// `FIELD=V1,V2,...` ([`Vary::parse`]).
        vary: String,
        /// PNG pixels per map pixel of the frames.
        scale: u32,
        threads: Option<usize>,
    },
}

/// The frames of a [`Task::Series`], in the series' order.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SeriesFrames {
    /// `b_tilde = 0.1`, one per frame.
    pub labels: Vec<String>,
    pub width: u32,
    pub height: u32,
    /// RGBA, `width x height` each.
    pub frames: Vec<Vec<u8>>,
    /// One line per neighbouring pair: the tipping matrix's summary.
    pub tipping: Vec<String>,
}

/// A [`Task`]'s answer.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub enum TaskAnswer {
    /// `None`: cancelled.
    Replay(Option<Replay>),
    Uncertainty(Result<UncertaintyReport, String>),
    Series(Result<SeriesFrames, String>),
}

impl Task {
    /// Run the task on this thread; `progress` hears trajectories done.
    pub fn run(self, cancel: &AtomicBool, progress: &(dyn Fn(usize) + Sync)) -> TaskAnswer {
        match self {
            Task::Replay {
                system,
                protocol,
                initial,
                frames,
            } => TaskAnswer::Replay(record(&system, &protocol, &initial, frames, cancel)),
            Task::Uncertainty {
                scene_toml,
                eps,
                directions,
                box_side,
                threads,
            } => {
                let scene = match Scene::parse(&scene_toml, std::path::Path::new("explorer")) {
                    Ok(scene) => scene,
                    Err(e) => return TaskAnswer::Uncertainty(Err(e.to_string())),
                };
                let engine = crate::backend::cpu_engine(threads);
                let control = Control { progress, cancel };
                TaskAnswer::Uncertainty(
                    uncertainty(
                        &scene,
                        &engine,
                        &eps,
                        directions,
                        box_side,
                        &control,
                        &|_| {},
                    )
                    .map_err(|e| e.to_string()),
                )
            }
            Task::Series {
                scene_toml,
                vary,
                scale,
                threads,
            } => TaskAnswer::Series(
                series_frames(
                    &scene_toml,
                    &vary,
                    scale,
                    threads,
                    &Control { progress, cancel },
                )
                .map_err(|e| e.to_string()),
            ),
        }
    }
}

/// Run a [`Task::Series`]: the map series, then its movie frames.
fn series_frames(
    scene_toml: &str,
    vary: &str,
    scale: u32,
    threads: Option<usize>,
    control: &Control,
) -> Result<SeriesFrames, crate::error::BasinsError> {
    use crate::study::continuation::fractions::Fractions;
    use crate::study::continuation::tipping::Tipping;
    let scene = Scene::parse(scene_toml, std::path::Path::new("explorer"))?;
    let vary = Vary::parse(vary)?;
    let engine = crate::backend::cpu_engine(threads);
    let series = compute_map_series(
        &scene,
        &vary,
        &engine,
        crate::model::classify::Catalogue::new(&scene.system),
        control,
        &SeriesRun::default(),
    )?;
    let labelled = series.series();
    let fractions = Fractions::of(&labelled);
    let frames = crate::render::series::movie_frames(
        &series,
        &fractions,
        &crate::paint::CpuPainter,
        Some(scale.max(1)),
    )?;
    let (width, height) = frames.first().map_or((0, 0), |f| f.dimensions());
    Ok(SeriesFrames {
        labels: (0..vary.values.len()).map(|k| vary.label(k)).collect(),
        width,
        height,
        frames: frames.into_iter().map(|f| f.into_raw()).collect(),
        tipping: Tipping::neighbours(&labelled)
            .iter()
            .map(Tipping::describe)
            .collect(),
    })
}

/// Trajectories done, as a task reports them.
pub type TaskProgress = Arc<dyn Fn(usize) + Send + Sync>;
/// Called once with the task's answer.
pub type TaskDone = Box<dyn FnOnce(TaskAnswer) + Send>;

/// Where one-off tasks run: a thread here ([`Threads`]), a Web Worker in
/// the browser (`web/`). `cancel` set before the end makes the answer
/// unwanted (a thread stops at its next check; a worker's answer is dropped).
pub trait TaskRunner {
    fn start(&self, task: Task, cancel: Arc<AtomicBool>, progress: TaskProgress, done: TaskDone);
}

/// Each task on a thread of its own.
pub struct Threads;

impl TaskRunner for Threads {
    fn start(&self, task: Task, cancel: Arc<AtomicBool>, progress: TaskProgress, done: TaskDone) {
        let name = match &task {
            Task::Replay { .. } => "basins-replay",
            Task::Uncertainty { .. } => "basins-determinacy",
            Task::Series { .. } => "basins-series",
        };
        std::thread::Builder::new()
            .name(name.into())
            .spawn(move || done(task.run(&cancel, progress.as_ref())))
            .expect("spawning a thread");
    }
}

/// A replay computed by a [`TaskRunner`] (a thread, or a browser's Web
/// Worker); poll [`ReplayJob::take`].
pub struct ReplayJob {
    pub pixel: (u32, u32),
    cancel: Arc<AtomicBool>,
    rx: std::sync::mpsc::Receiver<Option<Replay>>,
}

impl ReplayJob {
    pub fn spawn(
        pixel: (u32, u32),
        task: Task,
        runner: &dyn TaskRunner,
        wake: Arc<dyn Fn() + Send + Sync>,
    ) -> ReplayJob {
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        runner.start(
            task,
            Arc::clone(&cancel),
            Arc::new(|_| {}),
            Box::new(move |answer| {
                let replay = match answer {
                    TaskAnswer::Replay(replay) => replay,
                    TaskAnswer::Uncertainty(_) | TaskAnswer::Series(_) => None,
                };
                let _ = tx.send(replay);
                wake();
            }),
        );
        ReplayJob { pixel, cancel, rx }
    }

    /// The replay once it is ready (`Some(None)`: it was cancelled).
    pub fn take(&self) -> Option<Option<Replay>> {
        self.rx.try_recv().ok()
    }

    pub fn wait(&self) -> Option<Replay> {
        self.rx.recv().ok().flatten()
    }
}

impl Drop for ReplayJob {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}
