//! One-off background jobs of the explorer (a pixel's replay, the
//! determinacy panel's measurement), which report through a channel that
//! the app polls each frame.

/// Run `job` on a thread of its own. A browser's main thread has no threads
/// (wasm32 without shared memory): there the job runs at once, on this
/// thread, and the page waits for it; the map's own chunks never come here
/// (they go to the session's [`super::session::Executor`]).
pub fn spawn(name: &str, job: impl FnOnce() + Send + 'static) {
    #[cfg(not(target_arch = "wasm32"))]
    std::thread::Builder::new()
        .name(name.into())
        .spawn(job)
        .expect("spawning a thread");
    #[cfg(target_arch = "wasm32")]
    {
        let _ = name;
        job();
    }
}
