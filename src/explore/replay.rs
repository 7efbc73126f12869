//! Replay of one pixel's trajectory: the CPU finder run again from the pixel's
//! start, with snapshots of the positions taken between bounded advances,
//! then the protocol's post-pass ([`Resolution`]) as the engines run it.
//!
//! [`Finder::advance`] is resumable by design (the GPU kernel's shape), so
//! cutting the run into pieces changes nothing: the replayed run ends exactly
//! where the map's run ended (a test checks it). No hook inside the finder.

use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use crate::model::FinderOptions;
use crate::model::finder::Finder;
use crate::model::saddle::{Next, Resolution};
use crate::model::{Protocol, RunResult, Status, System};

/// One snapshot of a replayed trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub md_steps: u64,
    pub phi: f64,
    pub positions: Vec<f64>,
}

/// A recorded trajectory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Replay {
    pub system: System,
    pub frames: Vec<Snapshot>,
    pub result: RunResult,
}

/// Run `initial` to its end twice: once to learn its length, once taking
/// about `frames` snapshots evenly spaced in MD steps (plus the start and the
/// end). `None` if `cancel` is set first.
pub fn record(
    system: &System,
    protocol: &Protocol,
    initial: &[f64],
    frames: usize,
    cancel: &AtomicBool,
) -> Option<Replay> {
    // Advances between cancel checks in the first run.
    const CHECK: u64 = 1 << 20;
    let mut finder = Finder::new(system, protocol, initial);
    while finder.status() == Status::Running {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        finder.advance(CHECK);
    }
    let total = finder.md_steps().max(1);
    let budget = (total / frames.max(1) as u64).max(1);
    let mut finder = Finder::new(system, protocol, initial);
    let snap = |f: &Finder, offset: u64| Snapshot {
        md_steps: offset + f.md_steps(),
        phi: f.phi(),
        positions: f.positions().to_vec(),
    };
    let mut out = vec![snap(&finder, 0)];
    while finder.status() == Status::Running {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        finder.advance(budget);
        out.push(snap(&finder, 0));
    }
    // The protocol's post-pass (saddle checks, descents, confirmation,
    // settling) as the engines run it, so the replay ends where the map's
    // pixel ended; its resumed runs are recorded like the first one.
    let options = FinderOptions::default();
    let mut resolution = Resolution::new(initial);
    let mut run = finder.result();
    let result = loop {
        match resolution.next(system, protocol, options, run) {
            Next::Done(done) => break done,
            Next::Retry(mut retry) => {
                let offset = out.last().map_or(0, |s| s.md_steps);
                while retry.status() == Status::Running {
                    if cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    retry.advance(budget);
                    out.push(snap(&retry, offset));
                }
                run = retry.result();
            }
        }
    };
    let last = out.last().expect("the start is a frame");
    if last.positions != result.positions {
        // A descent or soft-mode step of the post-pass moved it last.
        out.push(Snapshot {
            md_steps: result.md_steps.max(last.md_steps + 1),
            phi: result.phi,
            positions: result.positions.clone(),
        });
    }
    Some(Replay {
        system: system.clone(),
        frames: out,
        result,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Preset, Sizes, find_packing};

    #[test]
    fn a_replay_ends_where_the_run_ends() {
        let system = System::new(2, Sizes::Mono).unwrap();
        let protocol = Preset::Standard.protocol();
        let initial = [0.3, 0.4, 0.7, 0.55];
        let first = find_packing(&system, &protocol, &initial);
        let direct = crate::model::saddle::resolve(
            &system,
            &protocol,
            FinderOptions::default(),
            &initial,
            first,
        );
        let replay = record(&system, &protocol, &initial, 50, &AtomicBool::new(false)).unwrap();
        assert_eq!(replay.result, direct);
        let last = replay.frames.last().unwrap();
        assert_eq!(last.positions, direct.positions);
        assert_eq!(replay.frames[0].positions, initial.to_vec());
        assert!(replay.frames.len() >= 40 && replay.frames.len() <= 60);
        assert!(
            replay
                .frames
                .windows(2)
                .all(|w| w[0].md_steps < w[1].md_steps)
        );
    }
}
