//! `basins` in a browser: the library's explorer app on eframe's
//! `WebRunner`, its map computed by the library's CPU engine in a pool of
//! Web Workers (each an instance of this same module), scenes shared by link.
//!
//! This crate is a shell: the app, the engine, the scene parser and the CSV
//! are the library's. What is here is only what a browser changes:
//! - [`pool`]: the Web Workers (`postMessage`) and the session's CPU executor;
//! - [`gpu`]: the GPU engine on WebGPU, finished in the workers, and `auto`'s race;
//! - [`files`]: downloads and the file picker for the Files panel;
//! - [`link`]: `#scene=` links;
//! - [`page`]: start-up and the `window.basins` contract for scripts.
//!
//! Natively the crate is empty: `scripts/web.sh build` builds it for
//! `wasm32-unknown-unknown`.

#[cfg(target_arch = "wasm32")]
mod files;
#[cfg(target_arch = "wasm32")]
mod gpu;
#[cfg(target_arch = "wasm32")]
pub mod link;
#[cfg(target_arch = "wasm32")]
mod page;
#[cfg(target_arch = "wasm32")]
mod pool;
