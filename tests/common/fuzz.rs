//! A counted property run for the fuzz tests: every case runs once, and the
//! counts (ran, accepted) are printed so that a note can report them.

use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

/// Runs `cases` inputs of `strategy` through `check` (no persisted
/// failures); prints and returns how many ran and how many `check` accepted.
pub fn counted<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    check: impl Fn(S::Value) -> Result<bool, TestCaseError>,
) -> (usize, usize) {
    let ran = AtomicUsize::new(0);
    let accepted = AtomicUsize::new(0);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&strategy, |input| {
            ran.fetch_add(1, Ordering::Relaxed);
            if check(input)? {
                accepted.fetch_add(1, Ordering::Relaxed);
            }
            Ok(())
        })
        .unwrap();
    let (ran, accepted) = (ran.into_inner(), accepted.into_inner());
    eprintln!("fuzz {name}: {ran} cases, {accepted} accepted");
    assert_eq!(ran, cases as usize, "every case ran once");
    (ran, accepted)
}
