//! The study's report, rebuilt from its [`StudyRecord`] alone: `report.md` and `index.html` (self-contained: the
//! variants' turntable GIFs and the SVG plots are files beside it, nothing is fetched), with the table of
//! variants as the course write-ups show theirs (one row a value: colour, geometry, numbers) and the plots:
//! each metric against each swept value, PSNR (or Chamfer) against training time, and the loss curves.

use super::grid::{last_part, safe};
use super::plots::{Chart, Series, draw};
use super::record::{Status, StudyRecord, VariantRecord, VariantResult};
use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::Path;

/// A metric of finished variants: its name, its unit in a label, and how to read it.
struct Metric {
    name: &'static str,
    label: &'static str,
    get: fn(&VariantResult) -> Option<f64>,
}

const METRICS: [Metric; 4] = [
    Metric { name: "psnr", label: "PSNR on held-out views (dB)", get: |r| r.psnr },
    Metric { name: "ssim", label: "SSIM on held-out views", get: |r| r.ssim },
    Metric { name: "thickness", label: "Surface thickness (weights' depth spread)", get: |r| r.thickness },
    Metric { name: "chamfer", label: "Chamfer distance", get: |r| r.chamfer },
];

/// Writes `DIR/plots/*.svg`, `DIR/report.md` and `DIR/index.html` for `study`.
pub fn write(dir: &Path, study: &StudyRecord) -> Result<()> {
    let plots = draw_plots(dir, study)?;
    let md = markdown(study, &plots);
    let html = html(study, &plots);
    for (name, text) in [("report.md", md), ("index.html", html)] {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// A drawn plot: its file relative to the study folder and its caption.
struct Plot {
    file: String,
    caption: String,
}

/// The label of a variant: its swept values (`alpha=10, beta=0.05`), or `base` without sweeps.
fn label(v: &VariantRecord) -> String {
    if v.assignments.is_empty() {
        return "base".into();
    }
    v.assignments.iter().map(|a| format!("{}={}", last_part(&a.key), a.value)).collect::<Vec<_>>().join(", ")
}

fn finished(study: &StudyRecord) -> impl Iterator<Item = (&VariantRecord, &VariantResult)> {
    study.variants.iter().filter_map(|v| v.result.as_ref().map(|r| (v, r)))
}

fn draw_plots(dir: &Path, study: &StudyRecord) -> Result<Vec<Plot>> {
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).with_context(|| format!("cannot create {}", plots_dir.display()))?;
    let mut plots = Vec::new();
    let mut add = |file: String, caption: String, chart: &Chart, series: Vec<Series>| -> Result<()> {
        if series.iter().all(|s| s.points.is_empty()) {
            return Ok(());
        }
        draw(&dir.join(&file), chart, &series)?;
        plots.push(Plot { file, caption });
        Ok(())
    };
    // Each metric against each swept key, one line for each combination of the other keys.
    for (i, key) in study.sweeps.iter().enumerate() {
        let mut values: Vec<String> = Vec::new();
        for v in &study.variants {
            if !values.contains(&v.assignments[i].value) {
                values.push(v.assignments[i].value.clone());
            }
        }
        for m in &METRICS {
            let mut series: Vec<Series> = Vec::new();
            for (v, r) in finished(study) {
                let Some(y) = (m.get)(r) else { continue };
                let x = values.iter().position(|s| *s == v.assignments[i].value).unwrap_or(0) as f64;
                let others: Vec<String> = v
                    .assignments
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, a)| format!("{}={}", last_part(&a.key), a.value))
                    .collect();
                let name = if others.is_empty() { m.name.to_string() } else { others.join(", ") };
                match series.iter_mut().find(|s| s.label == name) {
                    Some(s) => s.points.push((x, y)),
                    None => series.push(Series { label: name, points: vec![(x, y)], ..Default::default() }),
                }
            }
            let title = format!("{} against {key}", m.name.to_uppercase());
            let chart =
                Chart { title: &title, x_label: key, y_label: m.label, categories: &values, ..Default::default() };
            let file = format!("plots/{}_vs_{}.svg", m.name, safe(key));
            add(file, format!("{} against the swept {key}", m.label), &chart, series)?;
        }
    }
    // The timeline of every variant: its quality against training time, and its loss against steps.
    for (metric, get, label_y) in [
        ("psnr", (|t| t.psnr) as fn(&super::record::Moment) -> Option<f64>, "PSNR on held-out views (dB)"),
        ("chamfer", |t| t.chamfer, "Chamfer distance to held-out points"),
    ] {
        let series: Vec<Series> = finished(study)
            .map(|(v, r)| Series {
                label: label(v),
                points: r.timeline.iter().filter_map(|t| get(t).map(|y| (t.seconds, y))).collect(),
                ..Default::default()
            })
            .collect();
        let title = format!("{} against training time", metric.to_uppercase());
        let chart = Chart { title: &title, x_label: "training seconds", y_label: label_y, ..Default::default() };
        let caption = format!("{label_y} during training, every variant (training seconds: evaluations excluded)");
        add(format!("plots/{metric}_vs_time.svg"), caption, &chart, series)?;
    }
    let series: Vec<Series> = finished(study)
        .map(|(v, r)| Series {
            label: label(v),
            points: r.timeline.iter().filter_map(|t| t.loss.map(|l| (t.steps as f64, l))).collect(),
            ..Default::default()
        })
        .collect();
    let chart = Chart {
        title: "Loss",
        x_label: "steps",
        y_label: "mean total loss since the last point",
        ..Default::default()
    };
    add(
        "plots/loss.svg".into(),
        "Training loss of every variant (the mean over the steps between measurements)".into(),
        &chart,
        series,
    )?;
    Ok(plots)
}

/// A number to `digits` decimals, or an en dash.
pub(crate) fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// One table row's cells after the pictures: PSNR, SSIM, thickness, Chamfer, beta, steps, training s, wall s, status.
fn numbers(v: &VariantRecord) -> Vec<String> {
    let r = v.result.as_ref();
    let status = match (v.status, &v.error) {
        (Status::Failed, Some(e)) => format!("failed: {e}"),
        (s, _) => format!("{s:?}").to_lowercase(),
    };
    vec![
        num(r.and_then(|r| r.psnr), 2),
        num(r.and_then(|r| r.ssim), 4),
        num(r.and_then(|r| r.thickness), 4),
        num(r.and_then(|r| r.chamfer), 5),
        num(r.and_then(|r| r.beta), 4),
        r.map_or("–".into(), |r| r.steps.to_string()),
        num(r.map(|r| r.training_seconds), 1),
        num(r.map(|r| r.wall_seconds), 1),
        status,
    ]
}

const HEADERS: [&str; 12] = [
    "variant",
    "colour",
    "geometry",
    "PSNR (dB)",
    "SSIM",
    "thickness",
    "Chamfer",
    "beta",
    "steps",
    "training s",
    "wall s",
    "status",
];

/// The header lines shared by both reports: what was run and where.
fn preamble(study: &StudyRecord) -> Vec<String> {
    let mut lines = vec![format!("Config `{}`", study.config_name)];
    if !study.sweeps.is_empty() {
        lines.push(format!("swept: {}", study.sweeps.join(" × ")));
    }
    lines.push(format!("budget per variant: {}", study.budget.as_deref().unwrap_or("the config's epochs")));
    if !study.overrides.is_empty() {
        lines.push(format!("overrides: {}", study.overrides.join(" ")));
    }
    lines.push(format!("CPU: {}", study.cpu.as_deref().unwrap_or("unknown")));
    let done = study.variants.iter().filter(|v| v.status != Status::Pending).count();
    lines.push(format!("{done} of {} variants done", study.variants.len()));
    lines
}

fn markdown(study: &StudyRecord, plots: &[Plot]) -> String {
    let mut md = format!("# Study of `{}`\n\n", study.config_name);
    for l in preamble(study) {
        let _ = writeln!(md, "- {l}");
    }
    let _ = writeln!(md, "\n| {} |\n|{}", HEADERS.join(" | "), "---|".repeat(HEADERS.len()));
    for v in &study.variants {
        let picture = |f: &Option<String>| f.as_ref().map_or("–".into(), |f| format!("![]({f})"));
        let r = v.result.as_ref();
        let mut cells =
            vec![label(v), picture(&r.and_then(|r| r.colour.clone())), picture(&r.and_then(|r| r.geometry.clone()))];
        cells.extend(numbers(v));
        let _ = writeln!(md, "| {} |", cells.iter().map(|c| c.replace('|', "\\|")).collect::<Vec<_>>().join(" | "));
    }
    for p in plots {
        let _ = write!(md, "\n![{}]({})\n", p.caption, p.file);
    }
    md
}

/// `text` safe inside HTML.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn html(study: &StudyRecord, plots: &[Plot]) -> String {
    let title = escape(&format!("Study of {}", study.config_name));
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title>\n<style>\
         body{{font-family:sans-serif;margin:2em}} table{{border-collapse:collapse}} \
         td,th{{border:1px solid #ccc;padding:4px 8px;text-align:center}} img.frame{{width:128px}} \
         figure{{display:inline-block;margin:1em}}</style></head>\n<body>\n<h1>{title}</h1>\n<ul>\n"
    );
    for l in preamble(study) {
        let _ = writeln!(h, "<li>{}</li>", escape(&l));
    }
    h.push_str("</ul>\n<table>\n<tr>");
    for c in HEADERS {
        let _ = write!(h, "<th>{c}</th>");
    }
    h.push_str("</tr>\n");
    for v in &study.variants {
        let r = v.result.as_ref();
        let picture = |f: Option<&String>, what: &str| {
            f.map_or("–".into(), |f| format!("<img class=\"frame\" src=\"{}\" alt=\"{what} turntable\">", escape(f)))
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td>",
            escape(&label(v)),
            picture(r.and_then(|r| r.colour.as_ref()), "colour"),
            picture(r.and_then(|r| r.geometry.as_ref()), "geometry")
        );
        for c in numbers(v) {
            let _ = write!(h, "<td>{}</td>", escape(&c));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n<h2>Plots</h2>\n");
    for p in plots {
        let _ = writeln!(
            h,
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            escape(&p.file),
            escape(&p.caption),
            escape(&p.caption)
        );
    }
    h.push_str("</body></html>\n");
    h
}
