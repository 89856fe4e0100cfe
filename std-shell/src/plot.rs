//! Small plotting helpers (PNG through `plotters`' bitmap backend).
//!
//! Text is drawn with plotters' pure-Rust `ab_glyph` renderer and the DejaVu
//! Sans font embedded by the `dejavu` crate, so no system font library is
//! needed.

use crate::train::EpochRecord;
use anyhow::anyhow;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the embedded font as plotters' `sans-serif` (once).
pub fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// The paper's Figure 5 (left): training and validation loss over wall time,
/// log-scaled loss axis.
pub fn loss_curve_png(path: &Path, history: &[EpochRecord], title: &str) -> anyhow::Result<()> {
    register_font();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let pts = |f: fn(&EpochRecord) -> f64| -> Vec<(f64, f64)> {
        history
            .iter()
            .map(|r| (r.wall_s, f(r)))
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .collect()
    };
    let train = pts(|r| r.train_loss);
    let val = pts(|r| r.val_loss);
    let all = || train.iter().chain(&val);
    let t_max = all().map(|p| p.0).fold(1e-3, f64::max);
    let lo = all().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let hi = all().map(|p| p.1).fold(0.0, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo * 0.8, hi * 1.25)
    } else {
        (1e-6, 1.0)
    };
    crate::atomic::write_with(path, |tmp| {
        draw_loss_curve(tmp, path, train, val, t_max, lo, hi, title)
    })
}

/// Draws the loss curve into `tmp` (named `path` in errors).
#[allow(clippy::too_many_arguments)]
fn draw_loss_curve(
    tmp: &Path,
    path: &Path,
    train: Vec<(f64, f64)>,
    val: Vec<(f64, f64)>,
    t_max: f64,
    lo: f64,
    hi: f64,
    title: &str,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(tmp, (800, 500)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("plotting {}: {e:?}", path.display());
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..t_max * 1.02, (lo..hi).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("wall time (s)")
        .y_desc("MSE (sigmoid units)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(train, BLUE.stroke_width(2)))
        .map_err(e)?
        .label("train")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(val, RED.stroke_width(2)))
        .map_err(e)?
        .label("validation")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
