//! Writing files from the explorer: the map as `basins map` writes it (PNG,
//! CSV) and the window's screenshot.

use std::path::Path;

use eframe::egui;

use super::ExplorerApp;
use crate::error::BasinsError;
use crate::render;

/// How the Files panel's files come and go in a front end without paths
/// (the browser: downloads and a file picker). Native windows use paths
/// and need none.
pub trait Files {
    /// Offer `bytes` as a file named `name` (a download).
    fn save(&self, name: &str, bytes: Vec<u8>) -> Result<(), BasinsError>;
    /// Let the user pick a scene file; its text comes back through [`Files::opened`].
    fn choose(&self);
    /// Read a file dropped on the page; its text comes back through [`Files::opened`].
    fn dropped(&self, file: egui::DroppedFileHandle);
    /// A file picked or dropped since the last frame: its name and text.
    fn opened(&self) -> Option<(String, String)>;
}

impl ExplorerApp {
    /// Export the map as `basins map` would write it (PNG) and its CSV.
    pub fn export_png(&mut self, path: &Path) -> Result<(), BasinsError> {
        let img = self.map_png_image()?;
        crate::output::save_png_atomic(&img, path)
    }

    pub fn export_csv(&mut self, path: &Path) -> Result<(), BasinsError> {
        let map = self.session.map_for_export();
        map.write_csv_with_header(path, &map.provenance(self.session.precision()))
    }

    /// The CSV `basins map --data` writes for the map shown (pixels not yet
    /// computed as "not run"): the export and the browser's `basins.csv()`.
    pub fn map_csv(&self) -> String {
        let map = self.session.map_for_export();
        map.csv_text_with_header(&map.provenance(self.session.precision()))
    }

    /// The PNG `basins map` writes for the map shown, as bytes.
    pub fn map_png(&self) -> Result<Vec<u8>, BasinsError> {
        let img = self.map_png_image()?;
        crate::output::png_bytes(&img).map_err(|e| BasinsError::Format(format!("the PNG: {e}")))
    }

    /// The figure of `basins map` (title, axes, legend, caption), natively
    /// and in a browser alike: its text is an embedded font.
    fn map_png_image(&self) -> Result<image::RgbaImage, BasinsError> {
        let map = self.session.map_for_export();
        render::figure::map_figure(
            &map,
            &crate::paint::CpuPainter,
            None,
            self.session.precision(),
        )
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
