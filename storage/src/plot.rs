//! A picture of a track: the path with its stride points, start and end markers, the 1-sigma
//! uncertainty of each stride as an ellipse (axis-aligned: a stride record carries per-axis
//! sigmas, not a covariance), and a scale bar; equal scale on both axes.
//!
//! SVG or PNG (by the file's extension). Text is drawn with a DejaVu Sans subset bundled in
//! this crate (`assets/`, Bitstream Vera licence) through plotters' `ab_glyph` feature, so
//! the crate builds with cargo alone (no fontconfig/freetype) and PNG text looks the same on
//! every machine.

use crate::error::{Error, Result, StorageResult};
use crate::export::path_points;
use crate::model::Track;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Picture size, pixels.
pub const SIZE_PX: (u32, u32) = (1000, 800);

/// DejaVu Sans cut to ASCII plus ° ± σ − (36 kB): `pyftsubset DejaVuSans.ttf
/// --unicodes="U+0020-007E,U+00B0,U+00B1,U+03C3,U+2212"` (fonttools).
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");
const FONT_NAME: &str = "sans-serif";
const MARGIN_PX: u32 = 20;
const X_LABEL_PX: u32 = 45;
const Y_LABEL_PX: u32 = 65;
const CAPTION_PX: u32 = 40;

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FONT_NAME, FontStyle::Normal, FONT).is_err() {
            tracing::warn!("bundled plot font could not be loaded; text may be missing");
        }
    });
}

/// The image format of a plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormat {
    /// Scalable vector graphics.
    Svg,
    /// PNG bitmap.
    Png,
}

impl PlotFormat {
    /// The format for a file name's extension (`.svg`, `.png`).
    pub fn from_path(path: &Path) -> Option<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Some(PlotFormat::Svg),
            Some("png") => Some(PlotFormat::Png),
            _ => None,
        }
    }
}

/// A "nice" scale bar length (1, 2 or 5 times a power of ten) near `target_m`.
pub fn scale_bar_length_m(target_m: f64) -> f64 {
    if !(target_m.is_finite() && target_m > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(target_m.log10().floor());
    let m = target_m / p;
    let nice = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * p
}

fn fmt_len(m: f64) -> String {
    if m >= 1000.0 {
        format!("{} km", m / 1000.0)
    } else if m >= 1.0 {
        format!("{m} m")
    } else {
        format!("{} cm", (m * 100.0).round())
    }
}

/// Data ranges with equal metres per pixel on both axes.
fn ranges(track: &Track, size: (u32, u32)) -> ((f64, f64), (f64, f64)) {
    let pts = path_points(track);
    let (mut x0, mut x1, mut y0, mut y1) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for p in &pts {
        let [x, y, _] = p.position_m;
        x0 = x0.min(x - p.sigma_m[0]);
        x1 = x1.max(x + p.sigma_m[0]);
        y0 = y0.min(y - p.sigma_m[1]);
        y1 = y1.max(y + p.sigma_m[1]);
    }
    let span = (x1 - x0).max(y1 - y0).max(2.0);
    let pad = 0.08 * span;
    let (mut x0, mut x1, mut y0, mut y1) = (x0 - pad, x1 + pad, y0 - pad, y1 + pad);
    // Room at the bottom for the scale bar.
    y0 -= 0.06 * span;
    let w_px = f64::from(size.0.saturating_sub(2 * MARGIN_PX + Y_LABEL_PX).max(1));
    let h_px = f64::from(
        size.1
            .saturating_sub(2 * MARGIN_PX + X_LABEL_PX + CAPTION_PX)
            .max(1),
    );
    let (w, h) = (x1 - x0, y1 - y0);
    let m_per_px = (w / w_px).max(h / h_px);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    x0 = cx - m_per_px * w_px / 2.0;
    x1 = cx + m_per_px * w_px / 2.0;
    y0 = cy - m_per_px * h_px / 2.0;
    y1 = cy + m_per_px * h_px / 2.0;
    ((x0, x1), (y0, y1))
}

pub(crate) fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    track: &Track,
    title: &str,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let ((x0, x1), (y0, y1)) = ranges(track, root.dim_in_pixel());
    let mut chart = ChartBuilder::on(&root)
        .margin(MARGIN_PX)
        .caption(title, (FONT_NAME, 22))
        .x_label_area_size(X_LABEL_PX)
        .y_label_area_size(Y_LABEL_PX)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x, m (along the initial heading)")
        .y_desc("y, m")
        .label_style((FONT_NAME, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;

    let pts = path_points(track);
    let sigma_style = RGBColor(70, 130, 220).mix(0.28).filled();
    let mut first = true;
    for p in &track.points {
        let [x, y, _] = p.position_m;
        let (sx, sy) = (p.sigma_m[0], p.sigma_m[1]);
        if sx <= 0.0 && sy <= 0.0 {
            continue;
        }
        let ellipse: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let a = f64::from(k) / 40.0 * std::f64::consts::TAU;
                (x + sx * a.cos(), y + sy * a.sin())
            })
            .collect();
        let series = chart.draw_series(std::iter::once(Polygon::new(ellipse, sigma_style)))?;
        if first {
            series
                .label("1-sigma")
                .legend(move |(x, y)| Circle::new((x + 10, y), 6, sigma_style));
            first = false;
        }
    }
    let path_color = RGBColor(20, 60, 160);
    chart
        .draw_series(LineSeries::new(
            pts.iter().map(|p| (p.position_m[0], p.position_m[1])),
            path_color.stroke_width(2),
        ))?
        .label(format!("path ({})", track.info.method))
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], path_color.stroke_width(2)));
    chart.draw_series(
        track
            .points
            .iter()
            .map(|p| Circle::new((p.position_m[0], p.position_m[1]), 3, path_color.filled())),
    )?;
    let start = (0.0, 0.0);
    chart
        .draw_series(std::iter::once(TriangleMarker::new(
            start,
            9,
            RGBColor(0, 150, 60).filled(),
        )))?
        .label("start")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 7, RGBColor(0, 150, 60).filled()));
    if let Some(end) = pts.last() {
        let (ex, ey) = (end.position_m[0], end.position_m[1]);
        let red = RGBColor(200, 30, 30);
        chart
            .draw_series(std::iter::once(Cross::new(
                (ex, ey),
                8,
                red.stroke_width(3),
            )))?
            .label("end")
            .legend(move |(x, y)| Cross::new((x + 10, y), 6, red.stroke_width(3)));
    }

    // Scale bar, bottom left.
    let len = scale_bar_length_m((x1 - x0) / 5.0);
    let bx = x0 + 0.04 * (x1 - x0);
    let by = y0 + 0.05 * (y1 - y0);
    let tick = 0.012 * (y1 - y0);
    let black = BLACK.stroke_width(3);
    chart.draw_series([
        PathElement::new([(bx, by), (bx + len, by)], black),
        PathElement::new([(bx, by - tick), (bx, by + tick)], black),
        PathElement::new([(bx + len, by - tick), (bx + len, by + tick)], black),
    ])?;
    chart.draw_series(std::iter::once(Text::new(
        fmt_len(len),
        (bx, by + 3.0 * tick),
        (FONT_NAME, 16).into_font(),
    )))?;

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font((FONT_NAME, 14))
        .draw()?;
    root.present()?;
    Ok(())
}

pub(crate) fn title_of(track: &Track) -> String {
    format!(
        "trip {}: {:.1} m, {} strides, {:.0} s ({})",
        track.info.trip_id,
        track.info.distance_m,
        track.info.strides,
        track.info.duration_s,
        track.info.method
    )
}

/// Draws the track into an SVG document held in a string.
pub fn plot_svg_string(track: &Track) -> StorageResult<String> {
    register_font();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE_PX).into_drawing_area();
        draw(root, track, &title_of(track)).map_err(|e| Error::Plot(e.to_string()))?;
    }
    Ok(s)
}

/// Draws the track into `path` (`.svg` or `.png`).
pub fn plot_to_file(track: &Track, path: &Path) -> StorageResult<()> {
    Ok(plot_to_file_inner(track, path)?)
}

fn plot_to_file_inner(track: &Track, path: &Path) -> Result<()> {
    register_font();
    let format = PlotFormat::from_path(path).ok_or_else(|| {
        Error::InvalidInput(format!(
            "plot file {} must end in .svg or .png",
            path.display()
        ))
    })?;
    if path.is_dir() {
        return Err(Error::InvalidInput(format!(
            "plot file {} is a directory: give a file name ending in .svg or .png",
            path.display()
        )));
    }
    // Open the file first, so that a missing folder or a permission problem is reported with
    // the operating system's words and the path (not as a drawing-library error).
    std::fs::File::create(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let title = title_of(track);
    match format {
        PlotFormat::Svg => {
            let svg = plot_svg_string(track).map_err(|e| Error::Plot(e.to_string()))?;
            std::fs::write(path, svg).map_err(|source| Error::Io {
                path: path.to_owned(),
                source,
            })?;
        }
        PlotFormat::Png => {
            let root = BitMapBackend::new(path, SIZE_PX).into_drawing_area();
            draw(root, track, &title)
                .map_err(|e| Error::Plot(format!("could not write {}: {e}", path.display())))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_bar_lengths_are_nice() {
        assert_eq!(scale_bar_length_m(7.3), 5.0);
        assert_eq!(scale_bar_length_m(18.0), 20.0);
        assert_eq!(scale_bar_length_m(0.12), 0.1);
        assert_eq!(scale_bar_length_m(260.0), 200.0);
        assert_eq!(scale_bar_length_m(f64::NAN), 1.0);
        assert_eq!(fmt_len(2000.0), "2 km");
        assert_eq!(fmt_len(50.0), "50 m");
    }
}
