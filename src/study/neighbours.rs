//! The neighbour search: from every packing in a catalogue, starts on Method 1
//! shells just beyond its core size `l_c`, where the runs leave its basin and
//! land in the basins next to it; every packing found that way is searched
//! from in the next round, until a round finds nothing new.
//!
//! A census samples basins by volume, so a packing whose basin is small next
//! to its neighbours' can stay unseen for 10^5 starts. The search samples by
//! adjacency instead: a small basin is found from any large basin it touches.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::BasinsError;
use crate::engine::{Batch, Control, Engine};
use crate::model::Protocol;
use crate::model::classify::{Catalogue, Microstate, Outcome, classify_runs};
use crate::study::analysis::{method1_target, shell_starts};

/// How the search samples around each packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeighbourOptions {
    /// Shell radii, climbed in increasing order from each packing.
    pub radii: Vec<f64>,
    /// Starts on each shell.
    pub points: usize,
    /// Shells that reach another packing before a packing stops climbing
    /// (shells that miss its microstate only for another microstate of the
    /// same packing, or for the box wall, keep it climbing).
    pub beyond: usize,
    /// The most rounds (round 1 searches from the catalogue as given).
    pub max_rounds: usize,
    /// Seed of the shell points (stream `(seed, shell)` about each packing).
    pub seed: u64,
}

impl NeighbourOptions {
    /// A log ladder of radii from `0.005` to `0.5`, 16 steps (factor 1.36):
    /// fine enough that a shell lands within a factor 1.4 beyond `l_c`.
    pub fn default_radii() -> Vec<f64> {
        (0..16)
            .map(|k| 0.005 * 100f64.powf(k as f64 / 15.0))
            .collect()
    }

    pub fn validate(&self) -> Result<(), BasinsError> {
        if self.radii.is_empty() {
            return Err(BasinsError::invalid("the neighbour search needs radii"));
        }
        if let Some(bad) = self
            .radii
            .iter()
            .find(|l| !l.is_finite() || **l <= 0.0 || **l > 1.5)
        {
            return Err(BasinsError::invalid(format!(
                "radius {bad} is not a positive finite number up to the box diagonal"
            )));
        }
        if self.points == 0 || self.beyond == 0 || self.max_rounds == 0 {
            return Err(BasinsError::invalid(format!(
                "--points ({}), --beyond ({}) and --rounds ({}) must be at least 1",
                self.points, self.beyond, self.max_rounds
            )));
        }
        Ok(())
    }
}

impl Default for NeighbourOptions {
    fn default() -> Self {
        NeighbourOptions {
            radii: Self::default_radii(),
            points: 32,
            beyond: 2,
            max_rounds: 50,
            seed: 1,
        }
    }
}

/// What one packing's climb saw.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Climb {
    pub packing: usize,
    /// The largest radius below which every shell returned fully (Method 1's
    /// `l_c` on this ladder); `None` when the smallest did not.
    pub l_c: Option<f64>,
    /// Shells run.
    pub shells: usize,
    /// Packings reached from it (its own included), by catalogue number.
    pub reached: Vec<usize>,
}

/// One round: the packings searched from and what they found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeighbourRound {
    pub round: usize,
    pub climbs: Vec<Climb>,
    pub starts: usize,
    pub unstable: usize,
    pub failed: usize,
    pub md_steps: u64,
    /// Packings the catalogue did not hold before this round.
    pub new_packings: Vec<usize>,
    /// Catalogue size after the round.
    pub packings: usize,
}

/// The whole search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NeighbourReport {
    pub n: usize,
    pub protocol: Protocol,
    pub options: NeighbourOptions,
    pub backend: String,
    pub packings_before: usize,
    pub packings_after: usize,
    pub rounds: Vec<NeighbourRound>,
    /// True when the last round found nothing new (not stopped by `max_rounds`).
    pub converged: bool,
    pub starts: usize,
    pub md_steps: u64,
    pub elapsed_s: f64,
}

/// One round from `frontier`: each packing climbs the ladder until `beyond`
/// shells have reached another packing (or the ladder ends). Every
/// climbing packing's shell of one radius runs in one batch, so batches
/// stay wide however few points a shell has.
fn search_round(
    catalogue: &mut Catalogue,
    frontier: &[usize],
    round: usize,
    options: &NeighbourOptions,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
) -> Result<NeighbourRound, BasinsError> {
    let system = catalogue.system();
    let before = catalogue.packings.len();
    let mut radii = options.radii.clone();
    radii.sort_by(f64::total_cmp);
    let mut targets = Vec::with_capacity(frontier.len());
    for &p in frontier {
        targets.push(method1_target(catalogue, p)?);
    }
    let mut climbs: Vec<Climb> = frontier
        .iter()
        .map(|&packing| Climb {
            packing,
            l_c: None,
            shells: 0,
            reached: Vec::new(),
        })
        .collect();
    let mut crossings = vec![0usize; frontier.len()];
    let mut in_core = vec![true; frontier.len()];
    let (mut starts, mut unstable, mut failed, mut md_steps) = (0, 0, 0, 0u64);
    for (s, &l) in radii.iter().enumerate() {
        let active: Vec<usize> = (0..frontier.len())
            .filter(|&k| crossings[k] < options.beyond)
            .collect();
        if active.is_empty() {
            break;
        }
        let shells: Vec<Vec<f64>> = active
            .iter()
            .map(|&k| shell_starts(&targets[k].0, l, options.seed, s, options.points))
            .collect();
        let initial: Vec<f64> = shells.iter().flatten().copied().collect();
        if initial.is_empty() {
            // Every point of this radius fell outside the box: nothing to run.
            active.iter().for_each(|&k| {
                climbs[k].shells += 1;
                in_core[k] = false;
            });
            continue;
        }
        let batch = Batch {
            system: &system,
            protocol,
            initial: &initial,
        };
        let runs = engine.run(&batch, control)?;
        if runs.iter().any(Option::is_none) {
            return Err(BasinsError::Interrupted);
        }
        md_steps += runs.iter().flatten().map(|r| r.md_steps).sum::<u64>();
        starts += runs.len();
        let outcomes = classify_runs(catalogue, &runs);
        let mut offset = 0;
        for (&k, shell) in active.iter().zip(&shells) {
            let count = shell.len() / (2 * system.n());
            let shell_outcomes = &outcomes[offset..offset + count];
            let (returned, crossed) = tally_shell(
                shell_outcomes,
                &targets[k].1,
                &mut climbs[k],
                &mut unstable,
                &mut failed,
            );
            offset += count;
            climbs[k].shells += 1;
            // Method 1's core: points outside the box count as not returning.
            in_core[k] &= returned == options.points;
            if in_core[k] {
                climbs[k].l_c = Some(l);
            }
            crossings[k] += usize::from(crossed);
        }
    }
    for climb in &mut climbs {
        climb.reached.sort_unstable();
    }
    Ok(NeighbourRound {
        round,
        climbs,
        starts,
        unstable,
        failed,
        md_steps,
        new_packings: (before..catalogue.packings.len()).collect(),
        packings: catalogue.packings.len(),
    })
}

/// One climb's shell of outcomes: how many returned to its microstate
/// `target` and whether any crossed to another packing. The packings
/// reached are noted in `climb`; unstable and failed runs are counted.
fn tally_shell(
    outcomes: &[(Outcome, Option<usize>)],
    target: &Microstate,
    climb: &mut Climb,
    unstable: &mut usize,
    failed: &mut usize,
) -> (usize, bool) {
    let mut returned = 0;
    let mut crossed = false;
    for (outcome, _) in outcomes {
        match outcome {
            Outcome::Stable { microstate, .. } => {
                if microstate == target {
                    returned += 1;
                }
                crossed |= microstate.packing != climb.packing;
                if !climb.reached.contains(&microstate.packing) {
                    climb.reached.push(microstate.packing);
                }
            }
            Outcome::Unstable => *unstable += 1,
            Outcome::NotJammed => *failed += 1,
        }
    }
    (returned, crossed)
}

/// Search from `seeds` (catalogue numbers; all packings when empty), round
/// after round from the packings the last round found, until one finds none
/// or `max_rounds` have run. `after_round` sees each round with the catalogue
/// as it stands (the CLI saves it there, so an interrupt loses one round at most).
pub fn neighbour_search(
    catalogue: &mut Catalogue,
    seeds: &[usize],
    options: &NeighbourOptions,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
    after_round: &mut dyn FnMut(&NeighbourRound, &Catalogue) -> Result<(), BasinsError>,
) -> Result<NeighbourReport, BasinsError> {
    protocol.validate()?;
    options.validate()?;
    let started = Instant::now();
    let packings_before = catalogue.packings.len();
    if let Some(bad) = seeds.iter().find(|&&p| p >= packings_before) {
        return Err(BasinsError::invalid(format!(
            "the catalogue has no packing {bad} ({packings_before} packings)"
        )));
    }
    let mut frontier: Vec<usize> = if seeds.is_empty() {
        (0..packings_before).collect()
    } else {
        seeds.to_vec()
    };
    if frontier.is_empty() {
        return Err(BasinsError::invalid(
            "the catalogue holds no packing to search from: run a census into it first",
        ));
    }
    let mut rounds = Vec::new();
    while !frontier.is_empty() && rounds.len() < options.max_rounds {
        let round = search_round(
            catalogue,
            &frontier,
            rounds.len() + 1,
            options,
            protocol,
            engine,
            control,
        )?;
        after_round(&round, catalogue)?;
        frontier = round.new_packings.clone();
        rounds.push(round);
    }
    Ok(NeighbourReport {
        n: catalogue.n,
        protocol: *protocol,
        options: options.clone(),
        backend: engine.describe(),
        packings_before,
        packings_after: catalogue.packings.len(),
        converged: frontier.is_empty(),
        starts: rounds.iter().map(|r| r.starts).sum(),
        md_steps: rounds.iter().map(|r| r.md_steps).sum(),
        elapsed_s: started.elapsed().as_secs_f64(),
        rounds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_refuse_what_cannot_search() {
        let ok = NeighbourOptions::default();
        assert!(ok.validate().is_ok());
        for bad in [
            NeighbourOptions {
                radii: vec![],
                ..ok.clone()
            },
            NeighbourOptions {
                radii: vec![0.1, f64::NAN],
                ..ok.clone()
            },
            NeighbourOptions {
                radii: vec![-0.1],
                ..ok.clone()
            },
            NeighbourOptions {
                points: 0,
                ..ok.clone()
            },
            NeighbourOptions {
                beyond: 0,
                ..ok.clone()
            },
        ] {
            let err = bad.validate().unwrap_err().to_string();
            assert!(
                err.contains("radi") || err.contains("at least 1"),
                "unclear error: {err}"
            );
        }
    }
}
