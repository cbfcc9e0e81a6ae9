//! The plots of studies and fronts, drawn with `plotters` as SVG files beside the report: lines of points (or
//! points alone, or a marked point), one colour a series, on a numeric, a logarithmic or a categorical (the swept
//! values, evenly spaced) x axis and a numeric or logarithmic y axis.

use anyhow::{Result, anyhow};
use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// Its points joined by a line.
    #[default]
    Line,
    /// Its points alone.
    Points,
    /// Its points as large rings (a point to pick out, e.g. the shipped default).
    Marked,
}

/// One line of a chart.
#[derive(Default)]
pub struct Series {
    /// Its legend.
    pub label: String,
    /// Its points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
}

/// A chart to draw.
#[derive(Default)]
pub struct Chart<'a> {
    /// Its caption.
    pub title: &'a str,
    /// The x axis' description.
    pub x_label: &'a str,
    /// The y axis' description.
    pub y_label: &'a str,
    /// Names of x = 0, 1, 2, ... for a categorical axis (the swept values); empty for a numeric one.
    pub categories: &'a [String],
    /// A logarithmic x axis (points at x <= 0 are left out).
    pub log_x: bool,
    /// A logarithmic y axis (points at y <= 0 are left out).
    pub log_y: bool,
}

/// `v` on an axis: its logarithm on a logarithmic one (NaN, so left out, where it has none).
fn axis(v: f64, log: bool) -> f64 {
    if !log {
        v
    } else if v > 0.0 {
        v.log10()
    } else {
        f64::NAN
    }
}

/// The label of a tick at `v` on a logarithmic axis: `10^v` to two significant digits.
fn log_tick(v: &f64) -> String {
    let x = 10f64.powf(*v);
    if (0.01..1000.0).contains(&x) {
        let decimals = (1.0 - x.log10().floor()).max(0.0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.1e}")
    }
}

/// Pixels of every chart.
const SIZE: (u32, u32) = (640, 400);

/// Draws `series` as `chart` into the SVG file `path`.
pub fn draw(path: &Path, chart: &Chart, series: &[Series]) -> Result<()> {
    let fail = |e: String| anyhow!("{}: cannot draw the plot: {e}", path.display());
    let shown = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .map(|&(x, y)| (axis(x, chart.log_x), axis(y, chart.log_y)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    };
    let all: Vec<(f64, f64)> = series.iter().flat_map(shown).collect();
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
    if chart.log_x {
        mesh.x_label_formatter(&log_tick);
    }
    if chart.log_y {
        mesh.y_label_formatter(&log_tick);
    }
    if !chart.categories.is_empty() {
        mesh.x_labels(chart.categories.len() * 2 + 1).x_label_formatter(&category);
    }
    mesh.draw().map_err(|e| fail(e.to_string()))?;
    for (k, s) in series.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        let points = shown(s);
        let label = s.label.as_str();
        match s.style {
            Style::Line => {
                c.draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                    .map_err(|e| fail(e.to_string()))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2)));
            }
            Style::Points => {
                c.draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                    .map_err(|e| fail(e.to_string()))?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 8, y), 3, colour.filled()));
            }
            Style::Marked => {
                c.draw_series(points.iter().map(|&p| Circle::new(p, 8, colour.stroke_width(3))))
                    .map_err(|e| fail(e.to_string()))?
                    .label(label)
                    .legend(move |(x, y)| Circle::new((x + 8, y), 6, colour.stroke_width(3)));
            }
        }
        if s.style == Style::Line {
            c.draw_series(points.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| fail(e.to_string()))?;
        }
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
