//! Method 2 in its basic form: uniform random initial conditions, the distinct
//! packings and microstates they reach, and how often.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::map::classify_runs;
use crate::model::classify::{Catalogue, Outcome};
use crate::model::{Protocol, RunResult, Status, System};

/// The initial condition of sample `index`: its own ChaCha stream of `seed`, so
/// a sample never depends on batch size, thread count or backend.
pub fn random_start(n: usize, seed: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    (0..2 * n).map(|_| rng.random::<f64>()).collect()
}

/// Initial conditions of samples `range`, flattened.
pub fn random_starts(n: usize, seed: u64, range: std::ops::Range<u64>) -> Vec<f64> {
    range.flat_map(|k| random_start(n, seed, k)).collect()
}

/// One distinct packing as a census saw it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct PackingCount {
    /// Catalogue number.
    pub id: usize,
    pub count: usize,
    /// `count / samples` (failed and unstable runs count in the denominator).
    pub fraction: f64,
    pub phi_j: f64,
    pub rattlers: usize,
    /// Distinct polarizations seen in this census.
    pub polarizations: usize,
    /// Polarizations of the packing under the 8 symmetries.
    pub polarizations_total: usize,
    pub microstates_seen: usize,
}

/// A census result (serialised as the JSON of `basins census`).
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct CensusReport {
    pub n: usize,
    pub sizes: String,
    pub seed: u64,
    pub samples: usize,
    pub protocol: Protocol,
    pub protocol_description: String,
    pub backend: String,
    pub distinct_packings: Vec<PackingCount>,
    /// Microstates seen, counted by position (rattler swaps identified).
    pub microstates_seen: usize,
    /// `sum_n P_pol_n N_s! N_l!` over the packings seen (the paper's count).
    pub microstates_by_formula: f64,
    pub unstable: usize,
    pub failed: usize,
    /// Failed runs by status.
    pub failed_by_status: BTreeMap<String, usize>,
    pub mean_md_steps: f64,
    pub mean_compression_steps: f64,
    pub elapsed_s: f64,
}

/// Run `samples` random starts on `engine` and count what they reach.
pub fn run_census(
    system: &System,
    protocol: &Protocol,
    samples: usize,
    seed: u64,
    engine: &dyn Engine,
    catalogue: &mut Catalogue,
    control: &Control,
) -> Result<CensusReport, BasinsError> {
    protocol.validate()?;
    if samples == 0 {
        return Err(BasinsError::invalid("a census needs at least one sample"));
    }
    let started = Instant::now();
    let initial = random_starts(system.n(), seed, 0..samples as u64);
    let batch = Batch {
        system,
        protocol,
        initial: &initial,
    };
    let runs = engine.run(&batch, control);
    if runs.iter().any(Option::is_none) {
        return Err(BasinsError::Interrupted);
    }
    let outcomes = classify_runs(catalogue, &runs);
    Ok(summarise(
        system,
        protocol,
        seed,
        engine.describe(),
        catalogue,
        &runs,
        &outcomes.iter().map(|o| o.0).collect::<Vec<_>>(),
        started.elapsed().as_secs_f64(),
    ))
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    system: &System,
    protocol: &Protocol,
    seed: u64,
    backend: String,
    catalogue: &Catalogue,
    runs: &[Option<RunResult>],
    outcomes: &[Outcome],
    elapsed_s: f64,
) -> CensusReport {
    let samples = runs.len();
    let mut per_packing: BTreeMap<usize, (usize, BTreeSet<usize>, BTreeSet<usize>)> =
        BTreeMap::new();
    let mut microstates = BTreeSet::new();
    let mut unstable = 0;
    let mut failed_by_status = BTreeMap::new();
    let (mut md, mut comp) = (0f64, 0f64);
    for (run, outcome) in runs.iter().zip(outcomes) {
        let run = run.as_ref().expect("complete census");
        md += run.md_steps as f64;
        comp += run.compression_steps as f64;
        match *outcome {
            Outcome::Stable { microstate, id } => {
                let e = per_packing.entry(microstate.packing).or_default();
                e.0 += 1;
                e.1.insert(microstate.polarization);
                e.2.insert(id);
                microstates.insert(id);
            }
            Outcome::Unstable => unstable += 1,
            Outcome::NotJammed => {
                debug_assert_ne!(run.status, Status::Jammed);
                *failed_by_status
                    .entry(run.status.name().to_string())
                    .or_insert(0) += 1;
            }
        }
    }
    let mut distinct_packings: Vec<PackingCount> = per_packing
        .into_iter()
        .map(|(id, (count, pols, micro))| {
            let p = &catalogue.packings[id];
            PackingCount {
                id,
                count,
                fraction: count as f64 / samples as f64,
                phi_j: p.phi_j,
                rattlers: p.n_rattlers,
                polarizations: pols.len(),
                polarizations_total: catalogue.symmetric_polarizations(id),
                microstates_seen: micro.len(),
            }
        })
        .collect();
    distinct_packings.sort_by(|a, b| b.count.cmp(&a.count).then(a.id.cmp(&b.id)));
    let perms = system.label_permutations();
    let microstates_by_formula = distinct_packings
        .iter()
        .map(|p| p.polarizations_total as f64 * perms)
        .sum();
    CensusReport {
        n: system.n(),
        sizes: system.sizes().to_string(),
        seed,
        samples,
        protocol: *protocol,
        protocol_description: protocol.describe(),
        backend,
        distinct_packings,
        microstates_seen: microstates.len(),
        microstates_by_formula,
        unstable,
        failed: failed_by_status.values().sum(),
        failed_by_status,
        mean_md_steps: md / samples as f64,
        mean_compression_steps: comp / samples as f64,
        elapsed_s,
    }
}

impl std::fmt::Display for CensusReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "census: N = {} {}, {} samples, seed {}",
            self.n, self.sizes, self.samples, self.seed
        )?;
        writeln!(f, "protocol: {}", self.protocol_description)?;
        writeln!(f, "backend: {}", self.backend)?;
        writeln!(
            f,
            "distinct MS packings: {}   microstates seen: {} (by position; paper's formula: {})",
            self.distinct_packings.len(),
            self.microstates_seen,
            self.microstates_by_formula
        )?;
        writeln!(
            f,
            "  id    count  fraction   phi_J       rattlers  polarizations  microstates"
        )?;
        for p in &self.distinct_packings {
            writeln!(
                f,
                "  {:<4}  {:>5}  {:>8.4}   {:.7}   {:>8}  {:>6} of {:<4}  {:>11}",
                p.id,
                p.count,
                p.fraction,
                p.phi_j,
                p.rattlers,
                p.polarizations,
                p.polarizations_total,
                p.microstates_seen
            )?;
        }
        writeln!(
            f,
            "unstable (saddle) states: {} ({:.1}%)",
            self.unstable,
            100.0 * self.unstable as f64 / self.samples as f64
        )?;
        write!(f, "failed runs: {}", self.failed)?;
        for (status, k) in &self.failed_by_status {
            write!(f, "  {status}: {k}")?;
        }
        writeln!(f)?;
        write!(
            f,
            "mean MD steps per trajectory: {:.3e}, mean compression steps: {:.0}, {:.1} s",
            self.mean_md_steps, self.mean_compression_steps, self.elapsed_s
        )
    }
}
