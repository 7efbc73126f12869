//! The CPU engine on the Fig. 2 slice: trajectories/s and MD steps/s for the
//! reference protocol and the fast preset. Throughput is reported in
//! trajectories (criterion's "elements"); MD steps per trajectory are printed
//! beside it so MD steps/s follow.

use std::sync::atomic::AtomicBool;

use basins::engine::cpu::CpuEngine;
use basins::engine::{Batch, Control, Engine};
use basins::model::Preset;
use basins::scene::{Scene, shipped_scenes_dir};
use basins::study::bench::sample_pixels;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn fig2_slice(c: &mut Criterion) {
    let mut scene = Scene::load(&shipped_scenes_dir().join("fig2-b1.toml")).unwrap();
    let mut group = c.benchmark_group("fig2-slice");
    group.sample_size(10);
    for (preset, trajectories) in [(Preset::Fast, 16), (Preset::Reference, 2)] {
        scene.protocol = preset.protocol();
        let initial = sample_pixels(&scene, trajectories);
        let batch = Batch {
            system: &scene.system,
            protocol: &scene.protocol,
            initial: &initial,
        };
        let cancel = AtomicBool::new(false);
        let control = Control {
            progress: &|_| {},
            cancel: &cancel,
        };
        let engine = CpuEngine::default();
        let steps: u64 = engine
            .run(&batch, &control)
            .unwrap()
            .iter()
            .flatten()
            .map(|r| r.md_steps)
            .sum();
        eprintln!(
            "{}: {} trajectories, {:.3e} MD steps per trajectory",
            preset.name(),
            trajectories,
            steps as f64 / trajectories as f64
        );
        group.throughput(Throughput::Elements(trajectories as u64));
        group.bench_function(
            format!("{}/{}-trajectories", preset.name(), trajectories),
            |b| b.iter(|| engine.run(&batch, &control)),
        );
    }
    group.finish();
}

criterion_group!(benches, fig2_slice);
criterion_main!(benches);
