//! Fuzzing of every file users edit and copy between machines (issue 15):
//! scene text (extreme numbers; tests/scenes.rs has random bytes and edited
//! scenes), census records, map records, packing catalogues and merge
//! inputs. Whatever the input, the answer is `Ok` or an error naming the
//! file (and, for line-based files, the line): never a panic, a hang, an
//! abort from a huge allocation, or a NaN in a report or a painted image.
//! Each property prints how many cases it ran. Every computation fed from a
//! fuzzed file is tiny (N = 3, at most 8 samples or 6 pixels), so that no
//! input can make a case slow. One file per input surface, beside the
//! support and fixtures they share.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use basins::Choice;
use basins::engine::Control;
use basins::engine::cpu::CpuEngine;
use basins::model::classify::Catalogue;
use basins::model::{Precision, Preset, Sizes, Status};
use basins::paint::{ColorMode, LABEL_SCALAR};
use basins::render::legend::paint_input;
use basins::scene::{Scene, Slice};
use basins::study::analysis::ProfileOptions;
use basins::study::census::{
    CensusReport, CensusSpec, RecordsHeader, SampleRecord, Shard, merge_records, open_records,
    read_records, report, run_samples,
};
use basins::study::map::{MapRecordsHeader, MapRun, compute_map_resumable, map_plan};
use basins::study::records;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;
use serde_json::{Value, json};

#[path = "../common/mod.rs"]
mod common;
use common::fuzz::counted;

mod catalogues;
mod census_records;
mod edits;
mod fixtures;
mod map_records;
mod merges;
mod regressions;
mod scenes;
mod support;

use edits::*;
use fixtures::*;
use support::*;
