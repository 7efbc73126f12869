//! Method 2: uniform random initial conditions, the distinct packings and
//! microstates they reach, how often, and how far they travelled.
//!
//! A census is a [`CensusSpec`] and its per-sample [`SampleRecord`]s. Records are
//! what gets saved (a JSON-lines file, appended as samples finish), so a long
//! census resumes after an interrupt, splits into shards across a cluster and
//! merges back; the report is always recomputed from the records in sample
//! order, so it does not depend on how the work was split.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use web_time::Instant;

use serde::{Deserialize, Serialize};

use super::estimators::{self, Estimates, Estimator};
use super::records;
use super::richness::{Richness, richness};
use crate::engine::{Control, Engine};
use crate::error::BasinsError;
use crate::model::classify::classify_runs;
use crate::model::classify::{CREEPING, Catalogue, Outcome, analyze, force_imbalance};
use crate::model::effects::EffectLine;
use crate::model::{Precision, Protocol, RunResult, Sizes, Status, System};
use crate::study::analysis::{self, Profile, ProfileOptions, wilson_interval};
use crate::study::determinacy::{self, Nudging, Share};

pub use super::estimators::accumulation_step;
pub use crate::model::sampling::{random_start, random_starts};

/// What a census samples: the system, the protocol, how many starts, the seed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CensusSpec {
    pub n: usize,
    pub sizes: Sizes,
    pub protocol: Protocol,
    pub samples: u64,
    pub seed: u64,
    /// Nudged copies run beside every start (docs/determinacy.md).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub nudges: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

impl CensusSpec {
    pub fn system(&self) -> Result<System, BasinsError> {
        System::new(self.n, self.sizes)
    }
    pub fn validate(&self) -> Result<(), BasinsError> {
        self.system()?;
        self.protocol.validate()?;
        if self.samples == 0 {
            return Err(BasinsError::invalid("a census needs at least one sample"));
        }
        if self.nudges > crate::scene::MAX_NUDGES {
            return Err(BasinsError::invalid(format!(
                "{} nudged runs per start is above the {} allowed",
                self.nudges,
                crate::scene::MAX_NUDGES
            )));
        }
        Ok(())
    }
}

/// One part of a census split across `count` jobs: samples
/// `[index * M / count, (index + 1) * M / count)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 0-based (SLURM's `$SLURM_ARRAY_TASK_ID` with `--array=0-(COUNT-1)`).
    pub index: u32,
    pub count: u32,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// The samples of this shard. `u128`: `index * samples` overflows `u64`
    /// for a census of more than 2^32 samples; a count of 0 (only in an
    /// edited records header, which [`read_records`] refuses) is one shard.
    pub fn range(&self, samples: u64) -> std::ops::Range<u64> {
        let (k, c, m) = (
            self.index as u128,
            self.count.max(1) as u128,
            samples as u128,
        );
        let at = |k: u128| (k.min(c) * m / c) as u64;
        at(k)..at(k + 1)
    }
}

impl std::str::FromStr for Shard {
    type Err = BasinsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad =
            || BasinsError::invalid(format!("shard '{s}' is not K/COUNT with 0 <= K < COUNT"));
        let (k, c) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = k.trim().parse().map_err(|_| bad())?;
        let count: u32 = c.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

pub use super::records::{RecordsWriter, SampleRecord};

const RECORDS_FORMAT: &str = "basins-census-records/1";

/// First line of a census records file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordsHeader {
    pub format: String,
    pub spec: CensusSpec,
    pub shard: Shard,
}

impl records::RecordsLayout for RecordsHeader {
    fn check(&self) -> Result<(), String> {
        if self.format != RECORDS_FORMAT {
            return Err(format!(
                "format '{}', expected '{RECORDS_FORMAT}'",
                self.format
            ));
        }
        self.spec.validate().map_err(|e| e.to_string())?;
        if self.shard.count == 0 || self.shard.index >= self.shard.count {
            return Err(format!(
                "shard {}/{} is not K/COUNT with 0 <= K < COUNT",
                self.shard.index, self.shard.count
            ));
        }
        Ok(())
    }
    fn disks(&self) -> usize {
        self.spec.n
    }
    fn indices(&self) -> std::ops::Range<u64> {
        self.shard.range(self.spec.samples)
    }
    fn nudges(&self) -> usize {
        self.spec.nudges as usize
    }
}

/// Read a census records file; a torn last line (a run killed mid-write) is
/// dropped. A header that makes no sense, or a record outside its shard, of
/// the wrong size, repeated, or jammed with impossible numbers, is an error
/// naming the file and the line ([`records::read`]).
pub fn read_records(path: &Path) -> Result<(RecordsHeader, Vec<SampleRecord>), BasinsError> {
    records::read(path, "census records")
}

/// Open `path` for a census part: a new file gets a header; an existing one must
/// hold the same spec and shard, and its records are returned so that the run
/// resumes where it stopped.
pub fn open_records(
    path: &Path,
    spec: &CensusSpec,
    shard: Shard,
) -> Result<(RecordsWriter, Vec<SampleRecord>), BasinsError> {
    let header = RecordsHeader {
        format: RECORDS_FORMAT.into(),
        spec: *spec,
        shard,
    };
    if path.exists() {
        read_records(path)?;
    }
    records::open(path, &header, "census records", "census (spec or shard)")
}

/// Run the samples of `range` not in `done`, in batches of `batch_size`, handing
/// each finished batch to `sink` (the checkpoint). Returns the new records; on
/// interrupt returns what finished (also handed to `sink`) and `Interrupted`.
pub fn run_samples(
    spec: &CensusSpec,
    range: std::ops::Range<u64>,
    done: &BTreeSet<u64>,
    batch_size: usize,
    engine: &dyn Engine,
    control: &Control,
    sink: &mut dyn FnMut(&[SampleRecord]) -> Result<(), BasinsError>,
) -> Result<Vec<SampleRecord>, BasinsError> {
    spec.validate()?;
    let system = spec.system()?;
    let todo: Vec<u64> = range.filter(|i| !done.contains(i)).collect();
    let mut out = Vec::with_capacity(todo.len());
    let nudging = Nudging::floor(spec.nudges as usize, engine.precision());
    for chunk in todo.chunks(batch_size.max(1)) {
        let initial: Vec<f64> = chunk
            .iter()
            .flat_map(|&i| random_start(spec.n, spec.seed, i))
            .collect();
        let runs = nudging.run(&system, &spec.protocol, &initial, engine, control)?;
        let finished: Vec<SampleRecord> = chunk
            .iter()
            .zip(runs)
            .filter_map(|(&i, r)| r.map(|(own, n)| SampleRecord::with_nudged(i, own, n)))
            .collect();
        sink(&finished)?;
        let complete = finished.len() == chunk.len();
        out.extend(finished);
        if !complete || control.cancelled() {
            return Err(BasinsError::Interrupted);
        }
    }
    Ok(out)
}

/// Merge the records of several files (shards, or runs resumed elsewhere):
/// same spec everywhere, no sample twice. Sorted by sample index.
pub fn merge_records(
    parts: Vec<(RecordsHeader, Vec<SampleRecord>)>,
) -> Result<(CensusSpec, Vec<SampleRecord>), BasinsError> {
    let spec = parts
        .first()
        .map(|p| p.0.spec)
        .ok_or_else(|| BasinsError::invalid("nothing to merge"))?;
    spec.validate()?;
    let mut by_index = BTreeMap::new();
    for (k, (header, records)) in parts.into_iter().enumerate() {
        if header.spec != spec {
            return Err(BasinsError::invalid(format!(
                "the parts were made with different census specs: part {} differs from part 1",
                k + 1
            )));
        }
        for r in records {
            if r.index >= spec.samples {
                return Err(BasinsError::invalid(format!(
                    "sample {} of part {} is outside the census of {}",
                    r.index,
                    k + 1,
                    spec.samples
                )));
            }
            let index = r.index;
            if let Some((first, _)) = by_index.insert(index, (k, r)) {
                return Err(BasinsError::invalid(format!(
                    "sample {index} appears twice: in part {} and in part {}",
                    first + 1,
                    k + 1
                )));
            }
        }
    }
    let by_index: BTreeMap<u64, SampleRecord> =
        by_index.into_iter().map(|(i, (_, r))| (i, r)).collect();
    Ok((spec, by_index.into_values().collect()))
}

/// One distinct packing as a census saw it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PackingCount {
    /// Catalogue number.
    pub id: usize,
    pub count: usize,
    /// `P_n = count / samples` (failed and unstable runs count in the denominator).
    pub fraction: f64,
    /// 95% Wilson score interval of `P_n`.
    pub fraction_ci: [f64; 2],
    pub phi_j: f64,
    pub rattlers: usize,
    /// Distinct polarizations seen in this census.
    pub polarizations: usize,
    /// `P_pol_n`: polarizations of the packing under the 8 symmetries.
    pub polarizations_total: usize,
    pub microstates_seen: usize,
    /// `S_n(l)`, `f_n(l)` and the Gamma fit of `S_n / P_n`.
    pub profile: Profile,
    /// Of `count`, the starts whose nudged runs disagree: the part of `P_n`
    /// that round-off decides (`None`: a census without nudges).
    #[serde(default)]
    pub undetermined: Option<usize>,
}

/// A census result (serialised as the JSON of `basins census`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CensusReport {
    pub n: usize,
    pub sizes: String,
    pub seed: u64,
    pub samples: usize,
    pub protocol: Protocol,
    pub protocol_description: String,
    pub backend: String,
    /// Ordered by probability, most probable first.
    pub distinct_packings: Vec<PackingCount>,
    /// Microstates seen, counted by position (rattler swaps identified).
    pub microstates_seen: usize,
    /// `sum_n P_pol_n N_s! N_l!` over the packings seen (the paper's count).
    pub microstates_by_formula: f64,
    pub unstable: usize,
    pub failed: usize,
    /// Failed runs by status.
    pub failed_by_status: BTreeMap<String, usize>,
    /// `S(l) = sum_n P_n S_n(l)` and its Gamma fit.
    pub average_profile: Profile,
    /// Whether `l` left out the rattlers' coordinates.
    pub distance_without_rattlers: bool,
    pub mean_md_steps: f64,
    pub mean_compression_steps: f64,
    pub elapsed_s: f64,
    /// Kernel precision of the engine (`f64` on the CPU engine).
    #[serde(default)]
    pub precision: String,
    /// The error budget: what the shipped accuracy table measured for this
    /// protocol and precision (`accuracy::error_budget`), or "not measured".
    #[serde(default)]
    pub expected_error: String,
    /// Nudged runs per start, and the starts they leave undetermined (with
    /// the 95% interval); `None` without nudges.
    #[serde(default)]
    pub nudges: u32,
    #[serde(default)]
    pub undetermined: Option<Share>,
    /// Chao1 and Good-Turing on the packings' counts: how many distinct
    /// packings the sample predicts, seen or not.
    #[serde(default)]
    pub richness: Option<Richness>,
    /// Every richness estimator on the packings' counts (iChao1, ACE,
    /// jackknives), and the accumulation curve's Michaelis-Menten asymptote
    /// (absent in reports written before they were computed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimates: Option<Estimates>,
    /// Distinct packings against MS samples in sample order, every
    /// [`estimators::accumulation_step`] samples and at the end.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub accumulation: Vec<(usize, usize)>,
    /// The first [`UNSTABLE_LISTED`] unstable states, described, so that a
    /// remaining unstable share says which states it is.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unstable_states: Vec<UnstableState>,
    /// Jammed end states still creeping (`classify::CREEPING`), and how many
    /// of them the classification counted as MS packings.
    #[serde(default)]
    pub creeping: [usize; 2],
    /// How the packings were told apart: the tolerance, and the measured
    /// gap it must fall in (`None` in reports made before it was kept).
    #[serde(default)]
    pub spectra: Option<SpectrumSeparation>,
    /// A line per effect of the protocol that runs only where a state calls
    /// for it: on how many starts it ran and what it cost (empty in
    /// reports made before they were tallied).
    #[serde(default)]
    pub effects: Vec<EffectLine>,
}

/// The tolerance of "the same packing" beside what justifies it: how far one
/// packing's spectrum moves across its runs, and how close two distinct
/// packings' spectra come (the catalogue's, after the census).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SpectrumSeparation {
    pub tolerance: f64,
    pub largest_spread: f64,
    /// The [`SPECTRUM_PAIRS_LISTED`] closest pairs, closest first.
    pub closest: Vec<crate::model::classify::SpectrumPair>,
}

/// Closest packing pairs a report lists.
/// The seed of a census's per-sample streams when none is given
/// (`basins census --seed`, Python's `census`).
pub const DEFAULT_SEED: u64 = 1;

pub const SPECTRUM_PAIRS_LISTED: usize = 5;

/// At most this many unstable states are described in a report.
pub const UNSTABLE_LISTED: usize = 20;

/// An unstable final state: jammed, but with a zero or negative mode of the
/// backbone's dynamical matrix, or no backbone at all.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct UnstableState {
    /// Census sample index (its start is `random_start(n, seed, index)`).
    pub index: u64,
    pub phi: f64,
    /// Contacts, walls included.
    pub contacts: usize,
    /// Backbone disks, and rattlers.
    pub backbone: usize,
    pub rattlers: usize,
    /// Lowest eigenvalue of the backbone's dynamical matrix over its largest
    /// (`None`: empty backbone).
    pub lowest_mode: Option<f64>,
    /// The largest net force on one disk over the mean pair force
    /// (`classify::force_imbalance`): a few percent marks a state still
    /// creeping when the run stopped, not a saddle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_imbalance: Option<f64>,
}

/// The plan of a census shard: refused when its records would not fit in
/// memory, else its memory and estimated work (printed before it starts).
pub fn census_plan(
    spec: &CensusSpec,
    shard: Shard,
    precision: Precision,
) -> Result<crate::study::budget::Plan, BasinsError> {
    spec.validate()?;
    // Per sample: its record (positions) and its run in flight (start and
    // positions), plus the report's distances.
    let per_sample = 3 * 16 * spec.n as u64 + 2 * std::mem::size_of::<SampleRecord>() as u64 + 16;
    // With nudges the plan counts runs, K + 1 per sample.
    let runs = spec.nudges as usize + 1;
    crate::study::budget::Plan::new(
        if runs > 1 { "runs" } else { "samples" },
        shard.range(spec.samples).count() * runs,
        spec.n,
        per_sample,
        &spec.protocol,
        precision,
        crate::study::budget::Starts::Random,
    )
}

/// How a census runs: which samples, where its records go, the batch size.
pub struct CensusRun<'a> {
    pub spec: &'a CensusSpec,
    pub shard: Shard,
    /// Records file to append to and resume from (`None`: memory only).
    pub records: Option<&'a Path>,
    /// Samples per engine batch (and per records append).
    pub batch: usize,
}

/// Run the samples of `run.shard` that its records file does not hold yet,
/// appending every finished batch (a kill loses at most one batch); return
/// every record of the shard, sorted by index. `resumed` is told how many
/// samples were already on file. An interrupt returns
/// [`BasinsError::Interrupted`] with the finished batches on file.
pub fn run_resumable(
    run: &CensusRun,
    engine: &dyn Engine,
    control: &Control,
    resumed: &mut dyn FnMut(usize),
) -> Result<Vec<SampleRecord>, BasinsError> {
    run.spec.validate()?;
    let (mut writer, mut records) = match run.records {
        Some(path) => {
            let (w, existing) = open_records(path, run.spec, run.shard)?;
            (Some(w), existing)
        }
        None => (None, Vec::new()),
    };
    resumed(records.len());
    let done: BTreeSet<u64> = records.iter().map(|r| r.index).collect();
    let mut sink = |batch: &[SampleRecord]| match writer.as_mut() {
        Some(w) => w.append(batch),
        None => Ok(()),
    };
    let new = run_samples(
        run.spec,
        run.shard.range(run.spec.samples),
        &done,
        run.batch,
        engine,
        control,
        &mut sink,
    )?;
    records.extend(new);
    records.sort_by_key(|r| r.index);
    Ok(records)
}

/// The report of a whole census, stating the engine, its precision and the
/// error budget of the protocol (from the shipped accuracy table).
pub fn finish(
    spec: &CensusSpec,
    records: &[SampleRecord],
    catalogue: &mut Catalogue,
    profile: &ProfileOptions,
    backend: String,
    precision: Precision,
) -> Result<CensusReport, BasinsError> {
    let mut report = report_at(spec, records, catalogue, profile, precision)?;
    report.backend = backend;
    report.precision = precision.to_string();
    report.expected_error = crate::study::budget::error_budget(&report.protocol, precision);
    Ok(report)
}

/// [`run_resumable`] then [`finish`]: a whole census (every shard) run and
/// reported, its wall time included (what `basins census` and Python's
/// `basins.census` return).
pub fn run_and_finish(
    run: &CensusRun,
    engine: &dyn Engine,
    catalogue: &mut Catalogue,
    profile: &ProfileOptions,
    precision: Precision,
    control: &Control,
    resumed: &mut dyn FnMut(usize),
) -> Result<CensusReport, BasinsError> {
    let started = Instant::now();
    let records = run_resumable(run, engine, control, resumed)?;
    let mut report = finish(
        run.spec,
        &records,
        catalogue,
        profile,
        engine.describe(),
        precision,
    )?;
    report.elapsed_s = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Run a whole census in memory (no checkpoint) and report it.
pub fn run_census(
    system: &System,
    protocol: &Protocol,
    samples: usize,
    seed: u64,
    engine: &dyn Engine,
    catalogue: &mut Catalogue,
    control: &Control,
) -> Result<CensusReport, BasinsError> {
    let spec = CensusSpec {
        n: system.n(),
        sizes: system.sizes(),
        protocol: *protocol,
        samples: samples as u64,
        seed,
        nudges: 0,
    };
    let started = Instant::now();
    let run = CensusRun {
        spec: &spec,
        shard: Shard::WHOLE,
        records: None,
        batch: usize::MAX,
    };
    let records = run_resumable(&run, engine, control, &mut |_| {})?;
    let mut report = finish(
        &spec,
        &records,
        catalogue,
        &ProfileOptions::default(),
        engine.describe(),
        Precision::F64,
    )?;
    report.elapsed_s = started.elapsed().as_secs_f64();
    Ok(report)
}

impl CensusReport {
    /// Write the report as pretty JSON.
    pub fn save_json(&self, path: &Path) -> Result<(), BasinsError> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| BasinsError::Format(format!("{}: {e}", path.display())))?;
        crate::output::write_bytes_atomic(path, text.as_bytes())
    }
}

/// What a census counts for one packing.
#[derive(Default)]
struct Tally {
    count: usize,
    polarizations: BTreeSet<usize>,
    microstates: BTreeSet<usize>,
    /// `l` of every run that reached the packing.
    distances: Vec<f64>,
    /// Of `count`, the undetermined starts.
    undetermined: usize,
}

/// The report of a complete set of records (every sample of the spec once),
/// computed in f64.
pub fn report(
    spec: &CensusSpec,
    records: &[SampleRecord],
    catalogue: &mut Catalogue,
    options: &ProfileOptions,
) -> Result<CensusReport, BasinsError> {
    report_at(spec, records, catalogue, options, Precision::F64)
}

/// [`report`] of records computed in `precision` (what "the same final
/// configuration" of nudged runs means).
pub fn report_at(
    spec: &CensusSpec,
    records: &[SampleRecord],
    catalogue: &mut Catalogue,
    options: &ProfileOptions,
    precision: Precision,
) -> Result<CensusReport, BasinsError> {
    spec.validate()?;
    let system = spec.system()?;
    check_complete(spec, records, catalogue)?;
    let runs: Vec<Option<RunResult>> = records.iter().map(|r| Some(r.run())).collect();
    let outcomes: Vec<Outcome> = classify_runs(catalogue, &runs)
        .into_iter()
        .map(|o| o.0)
        .collect();
    let samples = records.len();
    let nudged = spec.nudges > 0;
    let undetermined: Vec<bool> = records
        .iter()
        .map(|r| {
            nudged
                && !determinacy::of_runs(&system, &r.run(), &r.nudged_runs(), precision)
                    .determined()
        })
        .collect();
    let tallies = Tallies::of(spec, &system, records, &outcomes, &undetermined, options);
    let perms = system.label_permutations();
    let distinct_packings = packing_counts(
        tallies.per_packing,
        catalogue,
        spec,
        samples,
        perms,
        options,
    );
    let microstates_by_formula = distinct_packings
        .iter()
        .map(|p| p.polarizations_total as f64 * perms)
        .sum();
    let average_profile = Profile::average(
        distinct_packings.iter().map(|p| (p.fraction, &p.profile)),
        spec.n,
        options,
    );
    let counts: Vec<usize> = distinct_packings.iter().map(|p| p.count).collect();
    let richness = richness(&counts);
    // In sample order, so that the curve is the one the census traced.
    let labels: Vec<usize> = outcomes
        .iter()
        .filter_map(|o| match o {
            Outcome::Stable { microstate, .. } => Some(microstate.packing),
            _ => None,
        })
        .collect();
    let step = estimators::accumulation_step(labels.len());
    let accumulation = estimators::accumulation(&labels, step);
    let estimates = Estimates::of_labels(&labels, step);
    Ok(CensusReport {
        n: spec.n,
        sizes: spec.sizes.to_string(),
        seed: spec.seed,
        samples,
        protocol: spec.protocol,
        protocol_description: spec.protocol.describe(),
        backend: String::new(),
        precision: String::new(),
        expected_error: String::new(),
        distinct_packings,
        microstates_seen: tallies.microstates.len(),
        microstates_by_formula,
        unstable: tallies.unstable,
        failed: tallies.failed_by_status.values().sum(),
        failed_by_status: tallies.failed_by_status,
        average_profile,
        distance_without_rattlers: options.exclude_rattlers,
        mean_md_steps: tallies.md_steps / samples as f64,
        mean_compression_steps: tallies.compression_steps / samples as f64,
        elapsed_s: 0.0,
        nudges: spec.nudges,
        undetermined: nudged
            .then(|| Share::of(undetermined.iter().filter(|u| **u).count(), samples)),
        richness,
        estimates,
        accumulation,
        unstable_states: tallies.unstable_states,
        creeping: tallies.creeping,
        spectra: Some(SpectrumSeparation {
            tolerance: catalogue.spectrum_tol,
            largest_spread: catalogue.largest_spectrum_spread(),
            closest: catalogue.closest_spectra(SPECTRUM_PAIRS_LISTED),
        }),
        effects: EffectLine::report(records.iter().map(|r| (&r.effects, r.md_steps))),
    })
}

/// The records are every sample of `spec` once, each as `read_records`
/// checks it on file (classification indexes positions by label), and the
/// catalogue is of the census's system.
fn check_complete(
    spec: &CensusSpec,
    records: &[SampleRecord],
    catalogue: &Catalogue,
) -> Result<(), BasinsError> {
    if catalogue.n != spec.n || catalogue.sizes != spec.sizes {
        return Err(BasinsError::invalid(format!(
            "the catalogue is for N = {} {}, the census for N = {} {}",
            catalogue.n, catalogue.sizes, spec.n, spec.sizes
        )));
    }
    let layout = RecordsHeader {
        format: RECORDS_FORMAT.into(),
        spec: *spec,
        shard: Shard::WHOLE,
    };
    if let Some((r, e)) = records
        .iter()
        .find_map(|r| r.check(&layout).err().map(|e| (r, e)))
    {
        return Err(BasinsError::invalid(format!("sample {}: {e}", r.index)));
    }
    if records.len() as u64 != spec.samples
        || records.iter().enumerate().any(|(k, r)| r.index != k as u64)
    {
        return Err(BasinsError::invalid(format!(
            "the records hold {} of the census's {} samples; run the missing ones first",
            records.len(),
            spec.samples
        )));
    }
    Ok(())
}

/// What one pass over the classified records counts.
#[derive(Default)]
struct Tallies {
    per_packing: BTreeMap<usize, Tally>,
    microstates: BTreeSet<usize>,
    unstable: usize,
    unstable_states: Vec<UnstableState>,
    failed_by_status: BTreeMap<String, usize>,
    /// Sums over the records, in record order.
    md_steps: f64,
    compression_steps: f64,
    /// Jammed states still creeping, and of those the ones classified stable.
    creeping: [usize; 2],
}

impl Tallies {
    fn of(
        spec: &CensusSpec,
        system: &System,
        records: &[SampleRecord],
        outcomes: &[Outcome],
        undetermined: &[bool],
        options: &ProfileOptions,
    ) -> Self {
        let mut t = Tallies::default();
        for ((record, outcome), &undetermined) in records.iter().zip(outcomes).zip(undetermined) {
            t.md_steps += record.md_steps as f64;
            t.compression_steps += record.compression_steps as f64;
            if record.status == Status::Jammed
                && force_imbalance(system, &record.positions, record.phi)
                    .is_some_and(|(f, _)| f > CREEPING)
            {
                t.creeping[0] += 1;
                t.creeping[1] += usize::from(matches!(outcome, Outcome::Stable { .. }));
            }
            match *outcome {
                Outcome::Stable { microstate, id } => {
                    let start = random_start(spec.n, spec.seed, record.index);
                    let rattler = if options.exclude_rattlers {
                        analyze(system, &record.positions, record.phi).rattler
                    } else {
                        vec![false; spec.n]
                    };
                    let l = analysis::distance(&start, &record.positions, &rattler);
                    let e = t.per_packing.entry(microstate.packing).or_default();
                    e.count += 1;
                    e.undetermined += undetermined as usize;
                    e.polarizations.insert(microstate.polarization);
                    e.microstates.insert(id);
                    e.distances.push(l);
                    t.microstates.insert(id);
                }
                Outcome::Unstable => {
                    t.unstable += 1;
                    if t.unstable_states.len() < UNSTABLE_LISTED {
                        t.unstable_states.push(unstable_state(system, record));
                    }
                }
                Outcome::NotJammed => {
                    *t.failed_by_status
                        .entry(record.status.name().to_string())
                        .or_insert(0) += 1;
                }
            }
        }
        t
    }
}

/// An unstable end state, described for the report.
fn unstable_state(system: &System, record: &SampleRecord) -> UnstableState {
    let a = analyze(system, &record.positions, record.phi);
    UnstableState {
        index: record.index,
        phi: record.phi,
        contacts: a.contacts.len(),
        backbone: a.backbone.len(),
        rattlers: a.n_rattlers(),
        lowest_mode: match (a.spectrum.first(), a.spectrum.last()) {
            (Some(lo), Some(hi)) if *hi > 0.0 => Some(lo / hi),
            _ => None,
        },
        force_imbalance: force_imbalance(system, &record.positions, record.phi).map(|(f, _)| f),
    }
}

/// One row per packing reached, most reached first.
fn packing_counts(
    per_packing: BTreeMap<usize, Tally>,
    catalogue: &Catalogue,
    spec: &CensusSpec,
    samples: usize,
    perms: f64,
    options: &ProfileOptions,
) -> Vec<PackingCount> {
    let nudged = spec.nudges > 0;
    let mut counts: Vec<PackingCount> = per_packing
        .into_iter()
        .map(|(id, tally)| {
            let p = &catalogue.packings[id];
            let pol_total = catalogue.symmetric_polarizations(id);
            let rattlers_left_out = if options.exclude_rattlers {
                p.n_rattlers
            } else {
                0
            };
            PackingCount {
                id,
                count: tally.count,
                fraction: tally.count as f64 / samples as f64,
                fraction_ci: wilson_interval(tally.count, samples),
                phi_j: p.phi_j,
                rattlers: p.n_rattlers,
                polarizations: tally.polarizations.len(),
                polarizations_total: pol_total,
                microstates_seen: tally.microstates.len(),
                profile: Profile::method2(
                    &tally.distances,
                    samples,
                    spec.n,
                    2 * (spec.n - rattlers_left_out),
                    pol_total as f64 * perms,
                    options,
                ),
                undetermined: nudged.then_some(tally.undetermined),
            }
        })
        .collect();
    counts.sort_by(|a, b| b.count.cmp(&a.count).then(a.id.cmp(&b.id)));
    counts
}

impl CensusReport {
    /// Read a report written by `basins census --json`.
    pub fn load(path: &Path) -> Result<CensusReport, BasinsError> {
        let text = std::fs::read_to_string(path).map_err(|e| BasinsError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| BasinsError::Scene {
            path: path.to_path_buf(),
            message: format!("not a census report: {e}"),
        })
    }
}

/// A count that may be astronomically large (the paper's microstate formula
/// at N = 100 exceeds 10^130): exact below a million, scientific above.
fn count_text(count: f64) -> String {
    if count.abs() < 1e6 {
        // `+ 0.0` turns the -0 of an empty sum into 0.
        format!("{:.0}", count + 0.0)
    } else {
        format!("{count:.3e}")
    }
}

impl CensusReport {
    /// The census, its protocol and engine, and what it found in sum.
    fn write_header(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "census: N = {} {}, {} samples, seed {}",
            self.n, self.sizes, self.samples, self.seed
        )?;
        writeln!(f, "protocol: {}", self.protocol_description)?;
        if !self.backend.is_empty() {
            writeln!(f, "backend: {}", self.backend)?;
        }
        if !self.precision.is_empty() {
            writeln!(f, "precision: {}", self.precision)?;
        }
        if !self.expected_error.is_empty() {
            writeln!(f, "{}", self.expected_error)?;
        }
        writeln!(
            f,
            "distinct MS packings N_s = {}   microstates seen N_m = {} (by position; paper's formula: {})",
            self.distinct_packings.len(),
            self.microstates_seen,
            count_text(self.microstates_by_formula)
        )?;
        if let Some(r) = &self.richness {
            writeln!(f, "{r}")?;
        }
        if let Some(e) = &self.estimates {
            let values: Vec<String> = e
                .values
                .iter()
                .filter(|(k, _)| {
                    !matches!(
                        k,
                        Estimator::Observed | Estimator::Chao1 | Estimator::MichaelisMenten
                    )
                })
                .map(|(k, v)| format!("{} {v:.1}", k.label()))
                .collect();
            let curve = e
                .michaelis_menten
                .map(|m| format!("; accumulation curve's asymptote {:.1}", m.s_max))
                .unwrap_or_default();
            writeln!(f, "other estimators: {}{curve}", values.join(", "))?;
        }
        if let Some(sep) = &self.spectra {
            let pairs: Vec<String> = sep
                .closest
                .iter()
                .map(|p| {
                    format!(
                        "{} and {} at {:.2e}",
                        p.packings[0], p.packings[1], p.distance
                    )
                })
                .collect();
            writeln!(
                f,
                "spectra: one packing below a relative difference of {:.0e}; largest spread of one packing across its runs {:.2e}; closest distinct pairs: {}",
                sep.tolerance,
                sep.largest_spread,
                if pairs.is_empty() {
                    "none".to_string()
                } else {
                    pairs.join(", ")
                }
            )?;
        }
        Ok(())
    }

    /// One row per packing found.
    fn write_packings(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  id    count   P_n      95% CI              phi_J       rattlers  polarizations  microstates  <l>     k       theta"
        )?;
        for p in &self.distinct_packings {
            // A packing seen once (or at one distance) has no Gamma fit: say so
            // with a dash rather than print NaN.
            let (mean, k, theta) = match p.profile.gamma {
                Some(g) => (
                    format!("{:<6.3}", g.mean),
                    format!("{:<6.2}", g.k),
                    format!("{:.4}", g.theta),
                ),
                None => ("-     ".into(), "-     ".into(), "-".into()),
            };
            writeln!(
                f,
                "  {:<4}  {:>5}  {:>7.4}  [{:.4}, {:.4}]  {:.7}   {:>8}  {:>6} of {:<4}  {:>11}  {mean}  {k}  {theta}",
                p.id,
                p.count,
                p.fraction,
                p.fraction_ci[0],
                p.fraction_ci[1],
                p.phi_j,
                p.rattlers,
                p.polarizations,
                p.polarizations_total,
                p.microstates_seen,
            )?;
        }
        Ok(())
    }

    /// Saddles and creeping end states.
    fn write_unstable(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "unstable (saddle) states: {} ({:.1}%)",
            self.unstable,
            100.0 * self.unstable as f64 / self.samples as f64
        )?;
        for u in self.unstable_states.iter().take(5) {
            let mode = match u.lowest_mode {
                Some(m) => format!("lowest mode {m:.1e} of the largest"),
                None => "empty backbone".into(),
            };
            let balance = match u.force_imbalance {
                Some(x) => format!(", largest net force {x:.1e} of the mean pair force"),
                None => String::new(),
            };
            writeln!(
                f,
                "  sample {}: phi {:.6}, {} contacts, backbone {} disks, {} rattlers, {mode}{balance}",
                u.index, u.phi, u.contacts, u.backbone, u.rattlers
            )?;
        }
        if self.creeping[0] > 0 {
            writeln!(
                f,
                "creeping end states (a net force above {CREEPING:.0e} of the mean pair force): {}, of them counted as MS packings: {}",
                self.creeping[0], self.creeping[1]
            )?;
        }
        Ok(())
    }

    /// Starts whose packing a nudge changes, if nudged.
    fn write_undetermined(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(u) = self.undetermined {
            writeln!(f, "undetermined starts ({} nudges each): {u}", self.nudges)?;
            let resting: Vec<String> = self
                .distinct_packings
                .iter()
                .filter_map(|p| {
                    let k = p.undetermined?;
                    (k > 0).then(|| format!("P{} {:.1}%", p.id, 100.0 * k as f64 / p.count as f64))
                })
                .collect();
            if !resting.is_empty() {
                writeln!(
                    f,
                    "  share of P_n resting on undetermined starts: {}",
                    resting.join(", ")
                )?;
            }
        }
        Ok(())
    }

    /// Failures, the average profile, effects and cost.
    fn write_totals(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "failed runs: {}", self.failed)?;
        for (status, k) in &self.failed_by_status {
            write!(f, "  {status}: {k}")?;
        }
        writeln!(f)?;
        if let Some(g) = self.average_profile.gamma {
            writeln!(
                f,
                "S(l): <l> = {:.4}, Gamma fit k = {:.3}, theta = {:.4}",
                g.mean, g.k, g.theta
            )?;
        }
        if self.effects.iter().any(|l| l.runs > 0) {
            writeln!(
                f,
                "effects (each runs only on the states that call for it):"
            )?;
            for line in &self.effects {
                writeln!(f, "  {}", line.describe())?;
            }
        }
        write!(
            f,
            "mean MD steps per trajectory: {:.3e}, mean compression steps: {:.0}, {:.1} s",
            self.mean_md_steps, self.mean_compression_steps, self.elapsed_s
        )
    }
}

impl std::fmt::Display for CensusReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.write_header(f)?;
        self.write_packings(f)?;
        self.write_unstable(f)?;
        self.write_undetermined(f)?;
        self.write_totals(f)
    }
}
