//! Shared plumbing for every chart the shell draws (benchmark figures,
//! training curves): fonts, colours, and writing one chart as both SVG and PNG.
//!
//! PNG text is rasterised with a font compiled into the binary (DejaVu Sans),
//! so pictures come out the same on a machine without any system fonts.

use anyhow::{anyhow, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONTS: Once = Once::new();

/// Registers the embedded font as `sans-serif` (idempotent).
pub fn init_fonts() {
    FONTS.call_once(|| {
        // A failure only means text is missing from PNGs; SVG text needs no font.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// A palette that stays readable in print (Okabe–Ito, plus two greys).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(100, 100, 100),
    RGBColor(0, 0, 0),
];

/// Something that can draw itself on any plotters backend.
pub trait Chart {
    /// Draws the chart onto `area` (already filled white).
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Maps a plotters drawing error into `anyhow`.
pub fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Draws `chart` twice, as `<stem>.svg` and `<stem>.png`, each written
/// whole or not at all ([`crate::atomic`]).
pub fn save_svg_png(stem: &Path, size: (u32, u32), chart: &impl Chart) -> Result<()> {
    init_fonts();
    if let Some(dir) = stem.parent() {
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        chart.draw(&root)?;
        root.present()
            .map_err(|e| anyhow!("drawing {}: {e}", svg.display()))?;
    }
    crate::atomic::write(&svg, text).with_context(|| format!("writing {}", svg.display()))?;
    let png = stem.with_extension("png");
    crate::atomic::write_with(&png, |tmp| {
        let root = BitMapBackend::new(tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        chart.draw(&root)?;
        root.present()
            .map_err(|e| anyhow!("writing {}: {e}", png.display()))
    })
}
