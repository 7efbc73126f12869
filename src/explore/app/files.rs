//! Files in and out of the explorer where the front end has no paths (the
//! [`Files`] a browser brings), and the screenshot writer.

use std::path::Path;

use eframe::egui;

use crate::error::BasinsError;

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
