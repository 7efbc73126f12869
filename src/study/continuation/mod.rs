//! Continuation over a protocol field: one scene's slice (a map series) or
//! one census's random starts (a census series) run at every value of one
//! field of [`crate::model::protocol::fields::FIELDS`], every value
//! classified under **one** catalogue so that a microstate keeps its number
//! and its colour across the series.
//!
//! The catalogue grows in the order the values are classified, so that
//! order is fixed by the values alone ([`Vary::classification_order`]:
//! ascending, ties in the order given): the same values given in another
//! order give the same numbers. Each value's runs are exactly what `basins
//! map` (or `basins census`) runs at that value, so a frame's CSV equals
//! `basins map --catalogue <the series' catalogue>` at its value byte for
//! byte. [`fractions`] and [`tipping`] read the per-start labels of a
//! [`Series`].

pub mod fractions;
pub mod tipping;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::census::{self, CensusReport, CensusRun, CensusSpec, Shard};
use super::map::{BasinMap, MapRun, compute_map_resumable};
use super::refine::Refine;
use crate::engine::{Control, Engine};
use crate::error::BasinsError;
use crate::model::Protocol;
use crate::model::classify::{Catalogue, Outcome, classify_runs};
use crate::model::protocol::fields::{self, Field, Kind, Value};
use crate::scene::Scene;
use crate::study::analysis::ProfileOptions;

/// Most values in one series: each is a whole map or census.
pub const MAX_VALUES: usize = 256;

/// One protocol field and the values a series runs it at.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    pub field: &'static Field,
    pub values: Vec<Value>,
}

impl Vary {
    /// `field` at `values`, each checked against the field's range.
    pub fn new(name: &str, values: Vec<Value>) -> Result<Vary, BasinsError> {
        let field = field_named(name)?;
        if values.is_empty() {
            return Err(BasinsError::invalid(format!(
                "--vary {}: no values (give e.g. {0}=1,2,3)",
                field.name
            )));
        }
        if values.len() > MAX_VALUES {
            return Err(BasinsError::invalid(format!(
                "--vary {}: {} values, at most {MAX_VALUES} in one series",
                field.name,
                values.len()
            )));
        }
        for v in &values {
            field.check(*v).map_err(|why| {
                BasinsError::invalid(format!("--vary {} = {v} {}", field.name, why.0))
            })?;
        }
        Ok(Vary { field, values })
    }

    /// Read `field=v1,v2,...`, `field=lin:A:B:COUNT` or `field=log:A:B:COUNT`
    /// (COUNT values from A to B, evenly or geometrically spaced; a log
    /// range is rounded to 4 significant digits so that its values print
    /// as typed: `log:0.01:10:7` is 0.01, 0.03162, 0.1, ...).
    pub fn parse(text: &str) -> Result<Vary, BasinsError> {
        let (name, spec) = text.split_once('=').ok_or_else(|| {
            BasinsError::invalid(format!(
                "--vary '{text}': expected FIELD=VALUES, e.g. b_tilde=0.01,0.1,1,10 or b_tilde=log:0.01:10:7 (the fields: {})",
                fields::names()
            ))
        })?;
        let field = field_named(name.trim())?;
        let spec = spec.trim();
        let bad =
            |why: String| BasinsError::invalid(format!("--vary {}={spec}: {why}", field.name));
        let values = if let Some(range) = spec
            .strip_prefix("lin:")
            .map(|r| (r, false))
            .or_else(|| spec.strip_prefix("log:").map(|r| (r, true)))
        {
            let (body, log) = range;
            let parts: Vec<&str> = body.split(':').collect();
            let [a, b, count] = parts[..] else {
                return Err(bad(
                    "a range is lin:START:END:COUNT or log:START:END:COUNT".into()
                ));
            };
            let num = |s: &str| {
                s.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("'{s}' is not a finite number")))
            };
            let (a, b) = (num(a)?, num(b)?);
            let count: usize = count
                .trim()
                .parse()
                .ok()
                .filter(|c| (1..=MAX_VALUES).contains(c))
                .ok_or_else(|| bad(format!("COUNT '{count}' is not 1 to {MAX_VALUES}")))?;
            if log && !(a > 0.0 && b > 0.0) {
                return Err(bad("a log range needs START and END above 0".into()));
            }
            let at = |k: usize| {
                let t = if count == 1 {
                    0.0
                } else {
                    k as f64 / (count - 1) as f64
                };
                if log {
                    round_significant(a * (b / a).powf(t), 4)
                } else {
                    a + (b - a) * t
                }
            };
            (0..count)
                .map(|k| match field.kind() {
                    Kind::Real => Ok(Value::Real(at(k))),
                    Kind::Count => Ok(Value::Count(at(k).round().max(0.0) as u64)),
                    Kind::Switch => Err(bad("a switch takes a list: true,false".into())),
                })
                .collect::<Result<Vec<_>, _>>()?
        } else {
            spec.split(',')
                .map(|v| {
                    field
                        .parse(v)
                        .map_err(|why| bad(format!("'{}' {}", v.trim(), why.0)))
                })
                .collect::<Result<Vec<_>, _>>()?
        };
        Vary::new(field.name, values)
    }

    /// `base` with the field at value `k`, checked whole (the rules between
    /// fields included).
    pub fn protocol_at(&self, base: &Protocol, k: usize) -> Result<Protocol, BasinsError> {
        let mut p = *base;
        (self.field.set)(&mut p, self.values[k]);
        p.validate()
            .map_err(|e| BasinsError::invalid(format!("at {}: {e}", self.label(k))))?;
        Ok(p)
    }

    /// The order the values are run and classified in: ascending, ties in
    /// the order given. The catalogue's numbers depend on the values only.
    pub fn classification_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.values.len()).collect();
        order.sort_by(|&a, &b| {
            self.values[a]
                .as_f64()
                .total_cmp(&self.values[b].as_f64())
                .then(a.cmp(&b))
        });
        order
    }

    /// `b_tilde = 0.1`.
    pub fn label(&self, k: usize) -> String {
        format!("{} = {}", self.field.name, self.values[k])
    }

    /// A file name part for value `k`: `02-b_tilde=0.1` (the index first, so
    /// that files sort in the series' order).
    pub fn file_stem(&self, k: usize) -> String {
        format!("{k:02}-{}={}", self.field.name, self.values[k])
    }

    /// The values as text, as `--vary` reads them back.
    pub fn describe(&self) -> String {
        let values: Vec<String> = self.values.iter().map(Value::to_string).collect();
        format!("{}={}", self.field.name, values.join(","))
    }
}

fn field_named(name: &str) -> Result<&'static Field, BasinsError> {
    fields::field(name).ok_or_else(|| {
        BasinsError::invalid(format!(
            "--vary: no protocol field named '{name}' (the fields: {})",
            fields::names()
        ))
    })
}

fn round_significant(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let text = format!("{:.*e}", (digits - 1) as usize, v);
    text.parse().unwrap_or(v)
}

/// What a start became at one value, as fractions and tipping matrices
/// count it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// A microstate (map series) or a packing (census series), by its
    /// number in the series' catalogue.
    State(usize),
    /// Jammed on a saddle (a zero mode or an empty backbone).
    Unstable,
    /// Did not jam.
    Failed,
}

impl Class {
    fn of(outcome: &Outcome, level: Level) -> Class {
        match (outcome, level) {
            (Outcome::Stable { id, .. }, Level::Microstate) => Class::State(*id),
            (Outcome::Stable { microstate, .. }, Level::Packing) => {
                Class::State(microstate.packing)
            }
            (Outcome::Unstable, _) => Class::Unstable,
            (Outcome::NotJammed, _) => Class::Failed,
        }
    }

    /// `microstate 3`, `packing 3`, `unstable`, `failed`.
    pub fn name(self, level: Level) -> String {
        match self {
            Class::State(id) => format!("{} {id}", level.name()),
            Class::Unstable => "unstable".into(),
            Class::Failed => "failed".into(),
        }
    }
}

/// What a series' states are: microstates (maps) or packings (censuses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Microstate,
    Packing,
}

impl Level {
    pub fn name(self) -> &'static str {
        match self {
            Level::Microstate => "microstate",
            Level::Packing => "packing",
        }
    }
}

/// One start at one value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StartLabel {
    /// `None`: not run (an interrupted map).
    pub class: Option<Class>,
    /// Whether its nudged copies agree (`None`: run without nudges).
    pub determined: Option<bool>,
}

/// Every start's label at every value of a series: what [`fractions`] and
/// [`tipping`] read.
#[derive(Clone, Debug)]
pub struct Series {
    pub vary: Vary,
    pub level: Level,
    /// Per value (in the order given), per start.
    pub labels: Vec<Vec<StartLabel>>,
    /// Whether the starts are a random sample (a census: fractions get
    /// 95% intervals) rather than a grid.
    pub sampled: bool,
    pub catalogue: Catalogue,
}

/// Where a series keeps its records and how it batches.
#[derive(Clone, Copy, Default)]
pub struct SeriesRun<'a> {
    /// Folder of one records file per value (`None`: memory only); the same
    /// call after an interrupt or a kill resumes from them.
    pub records: Option<&'a Path>,
    /// Starts per engine batch with records (0: the default).
    pub batch: usize,
    /// Maps: every pixel, or tile borders only.
    pub refine: Refine,
    /// Told before each value runs: its index and how many of its starts
    /// were already on file.
    pub starting: Option<&'a dyn Fn(usize, usize)>,
}

impl SeriesRun<'_> {
    fn records_path(&self, vary: &Vary, k: usize) -> Option<PathBuf> {
        self.records
            .map(|dir| dir.join(format!("records-{}.jsonl", vary.file_stem(k))))
    }
}

/// A map series: one [`BasinMap`] per value (in the order given), all under
/// the final catalogue.
#[derive(Clone, Debug)]
pub struct MapSeries {
    pub vary: Vary,
    pub maps: Vec<BasinMap>,
    pub catalogue: Catalogue,
}

/// Run `scene`'s slice at every value of `vary` on `engine`, classified
/// into `catalogue` in [`Vary::classification_order`]. An interrupt
/// returns [`BasinsError::Interrupted`] with the finished batches on file.
pub fn compute_map_series(
    scene: &Scene,
    vary: &Vary,
    engine: &dyn Engine,
    catalogue: Catalogue,
    control: &Control,
    run: &SeriesRun,
) -> Result<MapSeries, BasinsError> {
    scene.check()?;
    let scenes = (0..vary.values.len())
        .map(|k| {
            let mut s = scene.clone();
            s.protocol = vary.protocol_at(&scene.protocol, k)?;
            // The figure's title says which value it is; the CSV has no title.
            s.title = format!("{}, continued to {}", scene.title, vary.label(k));
            Ok(s)
        })
        .collect::<Result<Vec<Scene>, BasinsError>>()?;
    if let Some(dir) = run.records {
        std::fs::create_dir_all(dir).map_err(|e| BasinsError::io(dir, e))?;
    }
    let mut maps: Vec<Option<BasinMap>> = vec![None; scenes.len()];
    let mut catalogue = catalogue;
    for k in vary.classification_order() {
        let path = run.records_path(vary, k);
        let told = |done: usize| {
            if let Some(f) = run.starting {
                f(k, done)
            }
        };
        let map_run = MapRun {
            records: path.as_deref(),
            batch: run.batch,
            resumed: Some(&told),
            refine: run.refine,
        };
        let map = compute_map_resumable(&scenes[k], engine, catalogue, control, &map_run)?;
        if control.cancelled() {
            return Err(BasinsError::Interrupted);
        }
        catalogue = map.catalogue.clone();
        maps[k] = Some(map);
    }
    let maps = maps
        .into_iter()
        .map(|m| {
            let mut m = m.expect("every value ran");
            m.catalogue = catalogue.clone();
            m
        })
        .collect();
    Ok(MapSeries {
        vary: vary.clone(),
        maps,
        catalogue,
    })
}

impl MapSeries {
    /// Every pixel's microstate at every value.
    pub fn series(&self) -> Series {
        let labels = self
            .maps
            .iter()
            .map(|map| {
                map.pixels
                    .iter()
                    .map(|p| StartLabel {
                        class: p
                            .run
                            .as_ref()
                            .map(|_| Class::of(&p.outcome, Level::Microstate)),
                        determined: p.determinacy.map(|d| d.determined()),
                    })
                    .collect()
            })
            .collect();
        Series {
            vary: self.vary.clone(),
            level: Level::Microstate,
            labels,
            sampled: false,
            catalogue: self.catalogue.clone(),
        }
    }
}

/// A census series: one report per value (in the order given) over the same
/// random starts, all numbered by one catalogue.
#[derive(Clone, Debug)]
pub struct CensusSeries {
    pub vary: Vary,
    pub spec: CensusSpec,
    pub reports: Vec<CensusReport>,
    /// Per value, per sample: its packing.
    pub labels: Vec<Vec<StartLabel>>,
    pub catalogue: Catalogue,
}

/// Run the census `spec` (its starts fixed by its seed) at every value of
/// `vary`, reported into `catalogue` in [`Vary::classification_order`]:
/// each value's report equals `basins census` with the same seed and that
/// value, numbered by the series' catalogue.
pub fn compute_census_series(
    spec: &CensusSpec,
    vary: &Vary,
    engine: &dyn Engine,
    catalogue: Catalogue,
    profile: &ProfileOptions,
    control: &Control,
    run: &SeriesRun,
) -> Result<CensusSeries, BasinsError> {
    spec.validate()?;
    let system = spec.system()?;
    let precision = engine.precision();
    let specs = (0..vary.values.len())
        .map(|k| {
            Ok(CensusSpec {
                protocol: vary.protocol_at(&spec.protocol, k)?,
                ..*spec
            })
        })
        .collect::<Result<Vec<CensusSpec>, BasinsError>>()?;
    if let Some(dir) = run.records {
        std::fs::create_dir_all(dir).map_err(|e| BasinsError::io(dir, e))?;
    }
    let mut catalogue = catalogue;
    let mut reports: Vec<Option<CensusReport>> = vec![None; specs.len()];
    let mut labels: Vec<Vec<StartLabel>> = vec![Vec::new(); specs.len()];
    for k in vary.classification_order() {
        let path = run.records_path(vary, k);
        let census_run = CensusRun {
            spec: &specs[k],
            shard: Shard::WHOLE,
            records: path.as_deref(),
            batch: if run.batch == 0 {
                super::map::DEFAULT_RECORDS_BATCH
            } else {
                run.batch
            },
        };
        let started = web_time::Instant::now();
        let records = census::run_resumable(&census_run, engine, control, &mut |done| {
            if let Some(f) = run.starting {
                f(k, done)
            }
        })?;
        if control.cancelled() {
            return Err(BasinsError::Interrupted);
        }
        let mut report = census::finish(
            &specs[k],
            &records,
            &mut catalogue,
            profile,
            engine.describe(),
            precision,
        )?;
        report.elapsed_s = started.elapsed().as_secs_f64();
        // The report has classified every run: classifying again adds
        // nothing and gives the same numbers.
        let runs: Vec<_> = records.iter().map(|r| Some(r.run())).collect();
        labels[k] = classify_runs(&mut catalogue, &runs)
            .iter()
            .zip(&records)
            .map(|((outcome, _), r)| StartLabel {
                class: Some(Class::of(outcome, Level::Packing)),
                determined: (spec.nudges > 0).then(|| {
                    super::determinacy::of_runs(&system, &r.run(), &r.nudged_runs(), precision)
                        .determined()
                }),
            })
            .collect();
        reports[k] = Some(report);
    }
    Ok(CensusSeries {
        vary: vary.clone(),
        spec: *spec,
        reports: reports.into_iter().map(|r| r.expect("ran")).collect(),
        labels,
        catalogue,
    })
}

impl CensusSeries {
    pub fn series(&self) -> Series {
        Series {
            vary: self.vary.clone(),
            level: Level::Packing,
            labels: self.labels.clone(),
            sampled: true,
            catalogue: self.catalogue.clone(),
        }
    }
}

/// The plan line of a series: how many runs it is in all.
pub fn describe_plan(vary: &Vary, starts: usize, runs_per_start: usize) -> String {
    format!(
        "{} values of {} ({}), {starts} starts each, {} runs in all",
        vary.values.len(),
        vary.field.name,
        vary.values
            .iter()
            .map(Value::to_string)
            .collect::<Vec<_>>()
            .join(", "),
        vary.values.len() * starts * runs_per_start
    )
}

#[cfg(test)]
mod tests;
