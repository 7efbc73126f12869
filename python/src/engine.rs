//! Running an engine from Python: the keyword arguments every run takes as
//! an engine request, and [`detached`], which runs it off the GIL and
//! turns Ctrl-C into a cancel.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use basins::BasinsError;
use basins::backend::{BackendChoice, EngineRequest};
use basins::engine::Control;
use basins::engine::cpu::CpuLanes;
use basins::model::Precision;

use crate::errors::{OrPy, choice};

/// Run `job` without the GIL on a thread of its own. The calling thread
/// reports progress (`progress(k)` with the trajectories finished since
/// the last call) and checks for signals every 50 ms: a `KeyboardInterrupt`
/// (or an exception from `progress`) cancels the engines, waits for them to
/// stop at their next check, and is raised. A panic becomes a
/// `RuntimeError`; it never crosses into the interpreter.
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    progress: Option<Py<PyAny>>,
    job: impl FnOnce(&Control) -> Result<T, BasinsError> + Send,
) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let done = AtomicUsize::new(0);
    let tick = |k: usize| {
        done.fetch_add(k, Ordering::Relaxed);
    };
    let (joined, raised) = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let control = Control {
                    progress: &tick,
                    cancel: &cancel,
                };
                job(&control)
            });
            let mut reported = 0usize;
            let mut raised: Option<PyErr> = None;
            loop {
                let finished = worker.is_finished();
                if raised.is_none() {
                    let checked = Python::attach(|py| -> PyResult<()> {
                        py.check_signals()?;
                        let now = done.load(Ordering::Relaxed);
                        if now > reported {
                            if let Some(callback) = &progress {
                                callback.call1(py, (now - reported,))?;
                            }
                            reported = now;
                        }
                        Ok(())
                    });
                    if let Err(e) = checked {
                        cancel.store(true, Ordering::Relaxed);
                        raised = Some(e);
                    }
                }
                if finished {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            (worker.join(), raised)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    match joined {
        Ok(result) => result.py(),
        Err(panic) => {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "internal error in basins (please report it): {message}"
            )))
        }
    }
}

/// The engine request of the keyword arguments every run takes.
pub(crate) fn engine_request(
    backend: &str,
    threads: Option<usize>,
    precision: &str,
    lanes: &str,
) -> PyResult<EngineRequest> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads must be at least 1"));
    }
    Ok(EngineRequest {
        backend: choice::<BackendChoice>(backend, "backend")?,
        threads,
        lanes: choice::<CpuLanes>(lanes, "cpu_lanes")?,
        precision: choice::<Precision>(precision, "precision")?,
        ..Default::default()
    })
}
