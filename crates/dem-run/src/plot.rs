//! Plots as PNG and SVG: stress-strain (the paper's Figure 4 for one case)
//! and one `series.csv` column against another (`output.plots`).
//!
//! Text is drawn with DejaVu Sans embedded in the binary (its licence is in
//! `assets/`), so plotting needs no system font.

use std::path::Path;
use std::sync::Once;

use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use plotters::prelude::*;

/// One curve of a plot.
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// (strain, stress in Pa) points.
    pub points: &'a [(f64, f64)],
}

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font is valid"));
    });
}

/// Pixels of the PNG plot.
const SIZE: (u32, u32) = (1000, 700);

/// The axes of a plot: labels, and the factor each coordinate is shown
/// multiplied by.
#[derive(Clone, Copy, Debug)]
pub struct Axes<'a> {
    /// Abscissa label.
    pub x: &'a str,
    /// Ordinate label.
    pub y: &'a str,
    /// Factors on the abscissa and the ordinate.
    pub scale: (f64, f64),
}

/// The axes of a stress-strain plot.
const STRESS_STRAIN: Axes = Axes {
    x: "gauge strain (x 1e-3)",
    y: "net-section stress (MPa)",
    scale: (1e3, 1e-6),
};

/// Writes `stem.png` and `stem.svg`: stress (MPa) against strain (x 1e-3).
pub fn stress_strain(stem: &Path, title: &str, curves: &[Curve]) -> Result<(), String> {
    xy(stem, title, STRESS_STRAIN, curves)
}

/// Writes `stem.png` and `stem.svg` of `curves` on `axes`. Both are drawn
/// in memory, then written whole ([`dem_io::write_atomic`]).
pub fn xy(stem: &Path, title: &str, axes: Axes, curves: &[Curve]) -> Result<(), String> {
    register_font();
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area();
        draw(root, title, axes, curves)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(root, title, axes, curves)?;
    }
    let png = stem.with_extension("png");
    dem_io::write_atomic(&png, |w| {
        PngEncoder::new(w)
            .write_image(&rgb, SIZE.0, SIZE.1, ColorType::Rgb8)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| format!("{}: {e}", png.display()))?;
    let svg_path = stem.with_extension("svg");
    dem_io::write_atomic(&svg_path, |w| w.write_all(svg.as_bytes()))
        .map_err(|e| format!("{}: {e}", svg_path.display()))
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    axes: Axes,
    curves: &[Curve],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let (sx, sy) = axes.scale;
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 1e-6f64, 0.0f64, 1e-3f64);
    for c in curves {
        for &(e, s) in c.points {
            if e.is_finite() && s.is_finite() {
                x0 = x0.min(e * sx);
                x1 = x1.max(e * sx);
                y0 = y0.min(s * sy);
                y1 = y1.max(s * sy);
            }
        }
    }
    let (dx, dy) = ((x1 - x0) * 0.05, (y1 - y0) * 0.05);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d((x0 - dx)..(x1 + dx), (y0 - dy)..(y1 + dy))
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(axes.x)
        .y_desc(axes.y)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(err)?;
    let palette = [BLUE, RED, GREEN, MAGENTA, BLACK, CYAN];
    for (k, c) in curves.iter().enumerate() {
        let color = palette[k % palette.len()];
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|&(e, s)| (e * sx, s * sy)),
                color.stroke_width(2),
            ))
            .map_err(err)?
            .label(c.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|k| {
                let e = k as f64 * 1e-5;
                (e, 3e10 * e * (-e / 2e-4).exp())
            })
            .collect();
        let stem = dir.path().join("stress_strain");
        stress_strain(
            &stem,
            "test",
            &[Curve {
                label: "a",
                points: &pts,
            }],
        )
        .unwrap();
        let png = std::fs::read(stem.with_extension("png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("MPa"));
    }
}
