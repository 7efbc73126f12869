//! Writing files from the explorer: the map as `basins map` writes it (PNG,
//! CSV) and the window's screenshot.

use std::path::Path;

use eframe::egui;

use super::ExplorerApp;
use crate::error::BasinsError;
use crate::paint::CpuPainter;
use crate::render;

impl ExplorerApp {
    /// Export the map as `basins map` would write it (PNG) and its CSV.
    pub fn export_png(&mut self, path: &Path) -> Result<(), BasinsError> {
        let map = self.session.map_for_export();
        let img = render::figure::map_figure(&map, &CpuPainter, None, self.options.precision)?;
        crate::output::save_png_atomic(&img, path)
    }

    pub fn export_csv(&mut self, path: &Path) -> Result<(), BasinsError> {
        let map = self.session.map_for_export();
        map.write_csv_with_header(path, &map.provenance(self.options.precision))
    }
}

/// Save a screenshot of the window (`--screenshot`).
pub(super) fn save_color_image(image: &egui::ColorImage, path: &Path) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(|c| c.to_srgba_unmultiplied())
        .collect();
    let img = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| "screenshot has the wrong size".to_string())?;
    crate::output::save_png_atomic(&img, path).map_err(|e| e.to_string())
}
