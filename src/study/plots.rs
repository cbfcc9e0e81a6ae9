//! The study's plots, drawn with `plotters` as SVG files beside the report: lines of points, one colour a series,
//! on a numeric or a categorical (the swept values, evenly spaced) x axis.

use anyhow::{Result, anyhow};
use plotters::prelude::*;
use std::path::Path;

/// One line of a chart.
pub struct Series {
    /// Its legend.
    pub label: String,
    /// Its points `(x, y)`.
    pub points: Vec<(f64, f64)>,
}

/// A chart to draw.
pub struct Chart<'a> {
    /// Its caption.
    pub title: &'a str,
    /// The x axis' description.
    pub x_label: &'a str,
    /// The y axis' description.
    pub y_label: &'a str,
    /// Names of x = 0, 1, 2, ... for a categorical axis (the swept values); empty for a numeric one.
    pub categories: &'a [String],
}

/// Pixels of every chart.
const SIZE: (u32, u32) = (640, 400);

/// Draws `series` as `chart` into the SVG file `path`.
pub fn draw(path: &Path, chart: &Chart, series: &[Series]) -> Result<()> {
    let fail = |e: String| anyhow!("{}: cannot draw the plot: {e}", path.display());
    let all: Vec<(f64, f64)> =
        series.iter().flat_map(|s| s.points.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
    let (x0, x1) = padded(all.iter().map(|p| p.0), chart.categories.len());
    let (y0, y1) = padded(all.iter().map(|p| p.1), 0);
    let root = SVGBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let mut c = ChartBuilder::on(&root)
        .caption(chart.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| fail(e.to_string()))?;
    let category = |x: &f64| {
        let k = x.round();
        if (x - k).abs() < 1e-6 && k >= 0.0 {
            chart.categories.get(k as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let mut mesh = c.configure_mesh();
    mesh.x_desc(chart.x_label).y_desc(chart.y_label);
    if !chart.categories.is_empty() {
        mesh.x_labels(chart.categories.len() * 2 + 1).x_label_formatter(&category);
    }
    mesh.draw().map_err(|e| fail(e.to_string()))?;
    for (k, s) in series.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let points: Vec<(f64, f64)> =
            s.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite()).collect();
        c.draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(|e| fail(e.to_string()))?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
        c.draw_series(points.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
            .map_err(|e| fail(e.to_string()))?;
    }
    if series.len() > 1 {
        c.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| fail(e.to_string()))?;
    }
    root.present().map_err(|e| fail(e.to_string()))
}

/// The range of `values` with a margin (a categorical axis of `categories` values: -0.5 to n - 0.5).
fn padded(values: impl Iterator<Item = f64>, categories: usize) -> (f64, f64) {
    if categories > 0 {
        return (-0.5, categories as f64 - 0.5);
    }
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1e-3) };
    (lo - pad, hi + pad)
}
