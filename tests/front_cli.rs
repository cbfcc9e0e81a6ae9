//! `nsr front` end to end through the binary on tiny grids: the trace front of the composed pyramid (BVH on and
//! off), the marching-cubes front of the torus, the volume-rendering front of a tiny VolSDF trained here and the
//! training front of its summary.
//! Each writes a front.json that parses, whose front flags follow the rule (no other setting at least as fast and
//! as accurate and better in one), with the shipped default among its settings, an SVG plot and a report; bad
//! input is one line with exit code 2.

mod common;

use common::images::{TINY_VOLSDF, dataset_args, training_args};
use common::{nsr, ok};
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Reads `dir/front.json` and checks it: `n` settings with finite times, flags as the rule gives them, one
/// default (none for the training front), the plot and the report; returns the settings.
fn check_front(dir: &Path, n: usize) -> Vec<serde_json::Value> {
    let front: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("front.json")).unwrap()).unwrap();
    let settings = front["settings"].as_array().unwrap().clone();
    assert_eq!(settings.len(), n, "{front}");
    let point = |v: &serde_json::Value| (v["seconds"].as_f64().unwrap(), v["error"].as_f64().unwrap());
    for a in &settings {
        let (t, e) = point(a);
        assert!(t > 0.0 && t.is_finite() && e.is_finite() && e >= 0.0, "{a}");
        let dominated = settings.iter().map(point).any(|(u, f)| u <= t && f <= e && (u < t || f < e));
        assert_eq!(a["on_front"].as_bool().unwrap(), !dominated, "{a}");
    }
    assert!(settings.iter().any(|v| v["on_front"] == true));
    let training = front["front"] == "training";
    let defaults = if training { 0 } else { 1 };
    assert_eq!(settings.iter().filter(|v| v["default"] == true).count(), defaults, "{front}");
    let svg = std::fs::read_to_string(dir.join("front.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("the front"), "{}", &svg[..svg.len().min(200)]);
    assert_eq!(svg.contains("shipped default"), !training);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("front.svg") && (training || report.contains("the shipped default")), "{report}");
    settings
}

#[test]
fn trace_front_of_the_pyramid_with_and_without_the_bvh() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("trace");
    let args = ["front", "trace", "--config-name", "composed", "--size", "32", "32", "--iters", "8,64"];
    ok(&[&args[..], &["--eps", "1e-3,1e-5", "--repeats", "1", "--out", s(&dir)]].concat());
    // 2 iterations x 2 eps x BVH on/off, and the default (512, 1e-5, BVH on).
    let settings = check_front(&dir, 9);
    let default = settings.iter().find(|v| v["default"] == true).unwrap();
    assert_eq!((&default["params"]["max_iters"], &default["params"]["bvh"]), (&"512".into(), &"on".into()));
    // The BVH changes the time, not the hits: the same errors with it and without (the default, outside the
    // sweep, runs with it only).
    for on in settings.iter().filter(|v| v["params"]["bvh"] == "on" && v["default"] == false) {
        let same = |v: &&serde_json::Value| {
            v["params"]["bvh"] == "off"
                && v["params"]["max_iters"] == on["params"]["max_iters"]
                && v["params"]["eps"] == on["params"]["eps"]
        };
        let off = settings.iter().find(same).unwrap();
        assert_eq!(on["metrics"], off["metrics"], "{on} against {off}");
    }
    // At eps 1e-5 a hit is within 1e-4 of the closed form (verify's closed_form tolerance).
    assert!(default["metrics"]["hit_max"].as_f64().unwrap() < 1e-4, "{default}");
}

#[test]
fn trace_front_of_a_scene_of_every_primitive_kind() {
    // composed_large: 1000 shapes of all nine kinds (capsules, cones, octahedra, rounded boxes, ...).
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("trace");
    let args = ["front", "trace", "--config-name", "composed_large", "--size", "32", "32", "--iters", "64,512"];
    ok(&[&args[..], &["--eps", "1e-5", "--repeats", "1", "--out", s(&dir)]].concat());
    // 64 and 512 iterations (the default) with the BVH on and off.
    let settings = check_front(&dir, 4);
    // Given iterations enough, the tracer and the closed form agree on every pixel's hit or miss, and the hits
    // are within verify's closed_form tolerance (1e-4).
    for converged in settings.iter().filter(|v| v["params"]["max_iters"] == "512") {
        assert_eq!(converged["metrics"]["wrong"], 0.0, "{converged}");
        assert!(converged["metrics"]["hit_max"].as_f64().unwrap() < 1e-4, "{converged}");
    }
}

#[test]
fn mesh_front_of_the_torus() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("mesh");
    let args = ["front", "mesh", "--config-name", "torus", "--resolutions", "16,32", "--reference-resolution", "64"];
    ok(&[&args[..], &["--repeats", "1", "--out", s(&dir)]].concat());
    // 16, 32 and the shipped 128; the error falls with the cell size (about h^2), so every one is on the front
    // unless the shared machine makes a finer grid faster than a coarser one.
    let settings = check_front(&dir, 3);
    let error = |k: usize| settings[k]["error"].as_f64().unwrap();
    assert!(error(0) > 2.0 * error(1) && error(1) > 2.0 * error(2), "{settings:?}");
    assert_eq!(settings[2]["params"]["resolution"], "128");
}

#[test]
fn render_front_of_a_tiny_volsdf_and_bad_input() {
    let root = tempfile::tempdir().unwrap();
    let data = root.path().join("torus");
    ok(&dataset_args(&data).iter().map(String::as_str).collect::<Vec<_>>());
    let run = root.path().join("run");
    ok(&training_args("volsdf", &data, &run, &TINY_VOLSDF).iter().map(String::as_str).collect::<Vec<_>>());
    let ckpt = run.join("checkpoints/images");
    let dir = root.path().join("render");
    let args = ["front", "render", "--checkpoint", s(&ckpt), "--size", "16", "16", "--samples", "8,16"];
    let grid = ["--importance", "0,8", "--termination", "0,1e-2", "--reference-samples", "64", "--repeats", "1"];
    ok(&[&args[..], &grid, &["--out", s(&dir)]].concat());
    // 2 x 2 x 2 x skipping on/off, and the run's own (16 samples, no importance, termination 1e-4, skipping).
    let settings = check_front(&dir, 17);
    assert!(settings.iter().all(|v| v["metrics"]["psnr_db"].as_f64().unwrap() > 10.0), "{settings:?}");

    // The run's timeline (here only its end) as a training front.
    let dir = root.path().join("training");
    ok(&["front", "training", "--summary", s(&run.join("part_3_summary.json")), "--out", s(&dir)]);
    let settings = check_front(&dir, 1);
    assert_eq!(settings[0]["params"]["run"], "run");

    let out = root.path().join("bad");
    let fails = |args: &[&str], needles: &[&str]| common::assert_one_line_error(&nsr(args), args, needles);
    fails(&["front", "nope", "--out", s(&out)], &["unknown front `nope`", "trace, mesh, render or training"]);
    let missing = root.path().join("no_such_checkpoint");
    fails(&["front", "render", "--checkpoint", s(&missing), "--out", s(&out)], &["no_such_checkpoint"]);
    fails(&["front", "trace", "--out", s(&out)], &["--config-name"]);
    fails(&["front", "trace", "--config-name", "torus", "--iters", "0,8", "--out", s(&out)], &["--iters `0,8`"]);
    fails(&["front", "trace", "--config-name", "torus", "--error", "psnr", "--out", s(&out)], &["--error `psnr`"]);
    fails(&["front", "mesh", "--config-name", "torus", "--checkpoint", s(&ckpt), "--out", s(&out)], &["--checkpoint"]);
    fails(&["front", "training", "--out", s(&out)], &["--summary"]);
    assert!(!out.exists(), "a failed front wrote its folder");
}
