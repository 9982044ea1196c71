//! PNG figures of the report (plotters, the DejaVu Sans font that dem-run
//! embeds, so no system font is needed). Stress-strain figures use
//! `dem_run::plot::stress_strain`; the others are drawn here.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../../crates/dem-run/assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font is valid"));
    });
}

/// How a series is drawn.
#[derive(Clone, Copy)]
pub enum Style {
    /// A polyline.
    Line,
    /// Markers only.
    Points,
    /// A polyline with markers.
    LinePoints,
}

/// One series of a panel.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
}

/// One panel.
pub struct Panel {
    /// Caption.
    pub title: String,
    /// x axis label.
    pub x_desc: String,
    /// y axis label.
    pub y_desc: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
    /// Where the legend goes.
    pub legend: SeriesLabelPosition,
}

/// Writes a PNG with the panels side by side, each `w x h` pixels.
pub fn plot(path: &Path, panels: &[Panel], w: u32, h: u32) -> Result<(), String> {
    register_font();
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let root = BitMapBackend::new(path, (w * panels.len().max(1) as u32, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (p, a) in panels.iter().zip(&areas) {
        draw_panel(a, p)?;
    }
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (0.1, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (lo, hi) = if hi / lo < 1.5 {
            (lo / 1.5, hi * 1.5)
        } else {
            (lo, hi)
        };
        (lo / 1.3, hi * 1.3)
    } else {
        let d = if hi > lo {
            (hi - lo) * 0.06
        } else {
            lo.abs().max(1e-12) * 0.1
        };
        (lo - d, hi + d)
    }
}

/// Labelled points of a log axis: 1, 2, 5 x 10^k in the range (every
/// integer multiple when that gives fewer than three).
fn log_keys((lo, hi): (f64, f64)) -> Vec<f64> {
    let keys = |mults: &[f64]| {
        let mut out = Vec::new();
        let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        for k in k0..=k1 {
            for m in mults {
                let v = m * 10f64.powi(k);
                if v >= lo && v <= hi {
                    out.push(v);
                }
            }
        }
        out
    };
    let k = keys(&[1.0, 2.0, 5.0]);
    if k.len() >= 3 {
        k
    } else {
        keys(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let xr = range(
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)),
        p.log_x,
    );
    let yr = range(
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)),
        p.log_y,
    );
    let mut b = ChartBuilder::on(area);
    b.caption(&p.title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    match (p.log_x, p.log_y) {
        (false, false) => {
            let c = b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(err)?;
            finish(c, p)
        }
        (true, true) => {
            let c = b
                .build_cartesian_2d(
                    (xr.0..xr.1).log_scale().with_key_points(log_keys(xr)),
                    (yr.0..yr.1).log_scale().with_key_points(log_keys(yr)),
                )
                .map_err(err)?;
            finish(c, p)
        }
        (true, false) => {
            let c = b
                .build_cartesian_2d(
                    (xr.0..xr.1).log_scale().with_key_points(log_keys(xr)),
                    yr.0..yr.1,
                )
                .map_err(err)?;
            finish(c, p)
        }
        (false, true) => {
            let c = b
                .build_cartesian_2d(
                    xr.0..xr.1,
                    (yr.0..yr.1).log_scale().with_key_points(log_keys(yr)),
                )
                .map_err(err)?;
            finish(c, p)
        }
    }
}

fn finish<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    p: &Panel,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let short = |v: &f64| {
        let a = v.abs();
        if a == 0.0 {
            "0".to_string()
        } else if !(1e-3..1e5).contains(&a) {
            format!("{v:.0e}")
        } else if a >= 100.0 {
            format!("{v:.0}")
        } else {
            let s = format!("{v:.3}");
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        }
    };
    chart
        .configure_mesh()
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&short)
        .y_label_formatter(&short)
        .light_line_style(RGBColor(238, 238, 238))
        .x_desc(p.x_desc.as_str())
        .y_desc(p.y_desc.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .draw()
        .map_err(err)?;
    let palette = [
        BLUE,
        RED,
        GREEN,
        MAGENTA,
        BLACK,
        CYAN,
        RGBColor(230, 140, 0),
    ];
    for (k, s) in p.series.iter().enumerate() {
        let color = palette[k % palette.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|q| {
                q.0.is_finite()
                    && q.1.is_finite()
                    && (!p.log_x || q.0 > 0.0)
                    && (!p.log_y || q.1 > 0.0)
            })
            .collect();
        let line = matches!(s.style, Style::Line | Style::LinePoints);
        let marks = matches!(s.style, Style::Points | Style::LinePoints);
        if line {
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(err)?;
        }
        if marks {
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 5, color.filled())))
                .map_err(err)?;
        }
        // The legend entry: an empty series carries the label.
        let (la, ma) = (if line { 1.0 } else { 0.0 }, if marks { 1.0 } else { 0.0 });
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .map_err(err)?
            .label(s.label.as_str())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (20, 0)], color.mix(la).stroke_width(2))
                    + Circle::new((10, 0), 5, color.mix(ma).filled())
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(p.legend.clone())
        .draw()
        .map_err(err)?;
    Ok(())
}

/// The stress-strain figure (PNG; the SVG that dem-run's helper also
/// writes is removed to keep the report light).
pub fn stress_strain(
    stem: &Path,
    title: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<(), String> {
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let c: Vec<dem_run::plot::Curve> = curves
        .iter()
        .map(|(l, p)| dem_run::plot::Curve {
            label: l,
            points: p,
        })
        .collect();
    dem_run::plot::stress_strain(stem, title, &c)?;
    let _ = std::fs::remove_file(stem.with_extension("svg"));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_log_log_png() {
        let dir = std::env::temp_dir().join(format!("xtask-fig-{}", std::process::id()));
        let path = dir.join("f.png");
        let panel = |log| Panel {
            title: "t".into(),
            x_desc: "x".into(),
            y_desc: "y".into(),
            log_x: log,
            log_y: log,
            series: vec![Series {
                label: "a".into(),
                points: vec![(1.0, 0.1), (10.0, 0.01), (100.0, 0.0)],
                style: Style::LinePoints,
            }],
            legend: SeriesLabelPosition::UpperLeft,
        };
        plot(&path, &[panel(true), panel(false)], 400, 300).unwrap();
        let png = std::fs::read(&path).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let _ = std::fs::remove_dir_all(dir);
    }
}
