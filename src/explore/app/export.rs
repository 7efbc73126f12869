//! Writing files from the explorer: the map as `basins map` writes it (PNG,
//! CSV) and the window's screenshot.

use std::path::Path;

use super::ExplorerApp;
use crate::error::BasinsError;
use crate::render;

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
