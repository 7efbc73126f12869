//! The paper's Fig. 2(a) slice (`Scene::paper()`: N = 3 monodisperse, disk
//! 0 free, disks 1 and 2 fixed at (0.2, 0.6) and (0.45, 0.85)), for tests.

use std::sync::OnceLock;

use basins::scene::Scene;

/// `Scene::paper()`, parsed once per test binary.
fn paper_scene() -> &'static Scene {
    static PAPER: OnceLock<Scene> = OnceLock::new();
    PAPER.get_or_init(Scene::paper)
}

/// The paper's scene on a `side x side` grid, its own protocol (`fast`).
pub fn paper(side: u32) -> Scene {
    let mut scene = paper_scene().clone();
    scene.slice.width = side;
    scene.slice.height = side;
    scene
}

/// The paper's initial condition with disk 0 at `(x, y)`.
pub fn paper_start(x: f64, y: f64) -> Vec<f64> {
    paper_scene().slice.initial_condition([x, y])
}

/// Every pixel's initial condition of the paper's slice on a `width x
/// height` grid: pixel centres, row-major, row 0 at the top.
pub fn paper_slice(width: u32, height: u32) -> Vec<f64> {
    let mut slice = paper_scene().slice.clone();
    slice.width = width;
    slice.height = height;
    slice.initial_conditions()
}
