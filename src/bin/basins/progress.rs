//! Progress bars and signals: long runs show progress and stop cleanly.
//!
//! Ctrl-C (SIGINT) and SIGTERM (what SLURM sends before it preempts or
//! times out a job) set one cancel flag: the engines stop at their next
//! check, records are flushed, and the command exits with 130 after SIGINT
//! or 143 after SIGTERM, so a job script can tell a preemption from a
//! failure (2). A second Ctrl-C quits at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use indicatif::{ProgressBar, ProgressStyle};
use signal_hook::consts::{SIGINT, SIGTERM};

/// Exit status after SIGINT (128 + 2, as a shell reports it).
pub const EXIT_INTERRUPTED: i32 = 130;
/// Exit status after SIGTERM (128 + 15).
pub const EXIT_TERMINATED: i32 = 143;

struct Signals {
    cancel: Arc<AtomicBool>,
    terminated: Arc<AtomicBool>,
}

static SIGNALS: OnceLock<Signals> = OnceLock::new();

fn signals() -> &'static Signals {
    SIGNALS.get_or_init(|| {
        let cancel = Arc::new(AtomicBool::new(false));
        let terminated = Arc::new(AtomicBool::new(false));
        // Registration fails only for forbidden signals; these are not.
        // The conditional shutdown goes first: it sees the flag before the
        // first SIGINT sets it, so only a second SIGINT quits at once.
        let _ = signal_hook::flag::register_conditional_shutdown(
            SIGINT,
            EXIT_INTERRUPTED,
            Arc::clone(&cancel),
        );
        let _ = signal_hook::flag::register(SIGINT, Arc::clone(&cancel));
        let _ = signal_hook::flag::register(SIGTERM, Arc::clone(&cancel));
        let _ = signal_hook::flag::register(SIGTERM, Arc::clone(&terminated));
        Signals { cancel, terminated }
    })
}

/// The cancel flag that SIGINT and SIGTERM set (one for the whole process).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    Arc::clone(&signals().cancel)
}

/// The exit status of an interrupted command: 143 after SIGTERM, else 130.
pub fn interrupted_status() -> i32 {
    match SIGNALS.get() {
        Some(s) if s.terminated.load(Ordering::SeqCst) => EXIT_TERMINATED,
        _ => EXIT_INTERRUPTED,
    }
}

pub fn progress_bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{elapsed_precise}}] {{wide_bar}} {{pos}}/{{len}} ({{per_sec}}, eta {{eta}})"
        ))
        .expect("a valid template"),
    );
    bar
}
