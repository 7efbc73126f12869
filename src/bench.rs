//! Throughput measurements of the engines (`basins bench`). Speed is measured
//! here and in `benches/`, never asserted in tests.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::Serialize;

use crate::engine::cpu::CpuEngine;
use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::scene::Scene;

/// One engine's throughput on one batch.
#[derive(Clone, Debug, Serialize)]
pub struct Throughput {
    pub engine: String,
    pub trajectories: usize,
    pub md_steps: u64,
    pub seconds: f64,
    pub trajectories_per_s: f64,
    pub md_steps_per_s: f64,
}

impl Throughput {
    /// The rates of the finished runs of one batch that took `seconds`.
    pub fn of_runs(
        engine: String,
        runs: &[Option<crate::model::RunResult>],
        seconds: f64,
    ) -> Throughput {
        let seconds = seconds.max(1e-9);
        let done = runs.iter().flatten().count();
        let md_steps: u64 = runs.iter().flatten().map(|r| r.md_steps).sum();
        Throughput {
            engine,
            trajectories: done,
            md_steps,
            seconds,
            trajectories_per_s: done as f64 / seconds,
            md_steps_per_s: md_steps as f64 / seconds,
        }
    }
}

impl std::fmt::Display for Throughput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:<40} {:>6} traj  {:>9.3e} MD steps  {:>8.2} s  {:>9.2} traj/s  {:>9.3e} MD steps/s",
            self.engine,
            self.trajectories,
            self.md_steps as f64,
            self.seconds,
            self.trajectories_per_s,
            self.md_steps_per_s
        )
    }
}

/// `count` pixels spread evenly over the scene's slice, flattened.
pub fn sample_pixels(scene: &Scene, count: usize) -> Vec<f64> {
    let total = scene.slice.pixels();
    let count = count.clamp(1, total);
    (0..count)
        .flat_map(|k| {
            let pixel = k * total / count;
            let (col, row) = (
                (pixel % scene.slice.width as usize) as u32,
                (pixel / scene.slice.width as usize) as u32,
            );
            scene
                .slice
                .initial_condition(scene.slice.pixel_start(col, row))
        })
        .collect()
}

/// Time `engine` on `initial` (a flattened batch of the scene's system).
pub fn measure(
    engine: &dyn Engine,
    scene: &Scene,
    initial: &[f64],
) -> Result<Throughput, BasinsError> {
    let batch = Batch {
        system: &scene.system,
        protocol: &scene.protocol,
        initial,
    };
    let cancel = AtomicBool::new(false);
    let control = Control {
        progress: &|_| {},
        cancel: &cancel,
    };
    let start = Instant::now();
    let runs = engine.run(&batch, &control)?;
    Ok(Throughput::of_runs(
        engine.describe(),
        &runs,
        start.elapsed().as_secs_f64(),
    ))
}

/// The CPU engine on `count` pixels of the scene, plus its per-core rate.
pub fn cpu_bench(
    scene: &Scene,
    count: usize,
    threads: Option<usize>,
) -> Result<CpuBench, BasinsError> {
    let initial = sample_pixels(scene, count);
    let engine = CpuEngine {
        threads,
        ..Default::default()
    };
    let cores = threads.unwrap_or_else(rayon::current_num_threads);
    let throughput = measure(&engine, scene, &initial)?;
    Ok(CpuBench {
        protocol: scene.protocol.describe(),
        per_core_md_steps_per_s: throughput.md_steps_per_s / cores as f64,
        throughput,
        cores,
    })
}

#[derive(Clone, Debug, Serialize)]
pub struct CpuBench {
    pub protocol: String,
    pub throughput: Throughput,
    pub cores: usize,
    pub per_core_md_steps_per_s: f64,
}

impl std::fmt::Display for CpuBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "protocol: {}", self.protocol)?;
        writeln!(f, "{}", self.throughput)?;
        write!(
            f,
            "per core: {:.3e} MD steps/s ({} cores), mean {:.3e} MD steps per trajectory",
            self.per_core_md_steps_per_s,
            self.cores,
            self.throughput.md_steps as f64 / self.throughput.trajectories as f64
        )
    }
}
