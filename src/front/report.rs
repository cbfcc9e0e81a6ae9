//! A front's report, rebuilt from its [`FrontRecord`] alone: `front.json`, `front.svg` (error against time, every
//! setting a point, the front joined, the shipped default ringed) and `report.md` (what was measured, whether the
//! default is on the front, and a table of every setting).

use super::record::{FrontRecord, Setting};
use crate::study::plots::{Chart, Series, Style, draw};
use crate::study::record::write_json;
use crate::study::report::num;
use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::Path;

/// Writes `DIR/front.json`, `DIR/front.svg` and `DIR/report.md` for `front`.
pub fn write(dir: &Path, front: &FrontRecord) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    write_json(&dir.join("front.json"), front)?;
    plot(&dir.join("front.svg"), front)?;
    let path = dir.join("report.md");
    std::fs::write(&path, markdown(front)).with_context(|| format!("cannot write {}", path.display()))
}

/// The unit of a front's times: milliseconds when every setting takes under a second, else seconds.
fn unit(front: &FrontRecord) -> (f64, &'static str) {
    if front.settings.iter().all(|s| s.seconds < 1.0) { (1e3, "ms") } else { (1.0, "s") }
}

fn plot(path: &Path, front: &FrontRecord) -> Result<()> {
    let (scale, unit) = unit(front);
    let point = |s: &Setting| (s.seconds * scale, s.error);
    let by_time = |mut p: Vec<(f64, f64)>| {
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p
    };
    let mut series = Vec::new();
    match &front.series {
        // A line for each value of the series parameter, in the order they first come.
        Some(key) => {
            let mut names: Vec<&String> = Vec::new();
            for s in &front.settings {
                if let Some(v) = s.params.get(key).filter(|v| !names.contains(v)) {
                    names.push(v);
                }
            }
            for name in names {
                let points = front.settings.iter().filter(|s| s.params.get(key) == Some(name)).map(point).collect();
                series.push(Series { label: name.clone(), points: by_time(points), style: Style::Line });
            }
        }
        None => series.push(Series {
            label: "every setting".into(),
            points: front.settings.iter().map(point).collect(),
            style: Style::Points,
        }),
    }
    let on = front.settings.iter().filter(|s| s.on_front).map(point).collect();
    series.push(Series { label: "the front".into(), points: by_time(on), style: Style::Line });
    let default: Vec<(f64, f64)> = front.settings.iter().filter(|s| s.default).map(point).collect();
    if !default.is_empty() {
        series.push(Series { label: "shipped default".into(), points: default, style: Style::Marked });
    }
    let title = format!("{}: error against time", front.front);
    let x_label = format!("{} (log)", if unit == "ms" { "milliseconds" } else { "seconds" });
    let chart = Chart {
        title: &title,
        x_label: &x_label,
        y_label: &front.error,
        log_x: true,
        log_y: front.log_error,
        ..Default::default()
    };
    draw(path, &chart, &series)
}

/// Whether the default is on the front, and if not what beats it.
pub fn verdict(front: &FrontRecord) -> String {
    let Some(d) = front.settings.iter().find(|s| s.default) else { return "no shipped default among them".into() };
    if d.on_front {
        return format!("the shipped default ({}) is on the front", d.label());
    }
    let better = front
        .settings
        .iter()
        .filter(|s| s.on_front && s.seconds <= d.seconds && s.error <= d.error)
        .min_by(|a, b| a.seconds.total_cmp(&b.seconds));
    match better {
        Some(b) => format!(
            "the shipped default ({}) is NOT on the front: {} is at least as fast ({:.3} ms against {:.3}) and as \
             accurate ({:.3e} against {:.3e} {})",
            d.label(),
            b.label(),
            b.seconds * 1e3,
            d.seconds * 1e3,
            b.error,
            d.error,
            front.error
        ),
        None => format!("the shipped default ({}) is NOT on the front", d.label()),
    }
}

/// A metric for the table: a count as an integer, else four significant digits.
fn value(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e12 { format!("{v}") } else { format!("{v:.4e}") }
}

fn markdown(front: &FrontRecord) -> String {
    let mut md = format!("# Run time against error: {} ({})\n\n", front.front, front.subject);
    let _ = writeln!(md, "- reference: {}", front.reference);
    let _ = writeln!(md, "- time: {}", front.time);
    let _ = writeln!(md, "- error: {}", front.error);
    let _ = writeln!(md, "- CPU: {}", front.cpu.as_deref().unwrap_or("unknown"));
    let on = front.settings.iter().filter(|s| s.on_front).count();
    let _ = writeln!(md, "- {} settings, {on} on the front; {}\n", front.settings.len(), verdict(front));
    let params: Vec<&String> = front.settings.first().map(|s| s.params.keys().collect()).unwrap_or_default();
    let metrics: Vec<&String> = front.settings.first().map(|s| s.metrics.keys().collect()).unwrap_or_default();
    let mut head: Vec<String> = params.iter().map(|p| p.to_string()).collect();
    let (scale, unit) = unit(front);
    head.extend([unit.into(), "error".into()]);
    head.extend(metrics.iter().map(|m| m.to_string()));
    head.extend(["front".into(), "default".into()]);
    let _ = writeln!(md, "| {} |\n|{}", head.join(" | "), "---|".repeat(head.len()));
    for s in &front.settings {
        let mut cells: Vec<String> = params.iter().map(|p| s.params.get(*p).cloned().unwrap_or_default()).collect();
        cells.push(num(Some(s.seconds * scale), 3));
        cells.push(format!("{:.4e}", s.error));
        cells.extend(metrics.iter().map(|m| s.metrics.get(*m).map_or("–".into(), |&v| value(v))));
        cells.push(if s.on_front { "yes".into() } else { String::new() });
        cells.push(if s.default { "yes".into() } else { String::new() });
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    let _ = write!(md, "\n![{} error against time, the front joined, the default ringed](front.svg)\n", front.front);
    md
}
