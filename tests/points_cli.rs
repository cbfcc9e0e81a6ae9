//! The `points` job end to end on a small synthetic cloud (no data download): training writes the GIFs, mesh,
//! summary and checkpoints; `nsr mesh` and `nsr eval` read the checkpoint; bad input is one line with exit code 2;
//! a diverging run stops with exit code 3; a loss spike warns and the run goes on. Killed and failing runs are `points_crash.rs`'s.

mod common;

use common::points::{nsr, scratch, small_args, sphere_cloud, summary};
use std::path::Path;
use std::process::Output;

fn run(args: &[String]) -> Output {
    nsr().args(args).output().unwrap()
}

#[test]
fn points_trains_meshes_and_evaluates() {
    let dir = scratch("run");
    sphere_cloud(&dir);
    let out = run(&small_args(&dir, &["training.eval_at_seconds=[0.0]"]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["part_2_input.gif", "part_2.gif", "part_2.ply", "checkpoints/points/checkpoint.json"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let s = summary(&dir);
    assert_eq!(s["epochs"], 6);
    // 400 training points in batches of 200: two steps per epoch.
    assert_eq!(s["steps"], 12);
    assert_eq!(s["step"], "fused");
    assert!(s["chamfer"]["chamfer"].as_f64().unwrap().is_finite());
    // The evaluation at 0 s ran after the first step.
    assert_eq!(s["timeline"][0]["steps"], 1);
    // After one step the surface may still lie outside the box (then the Chamfer entry is null).
    assert!(s["timeline"][0].get("chamfer").is_some());
    let gif = image::open(dir.join("part_2_input.gif")).unwrap().into_rgb8();
    assert!(gif.pixels().filter(|p| p.0 != [0, 0, 0]).count() > 20, "the cloud is visible");

    let ckpt = dir.join("checkpoints/points");
    let ply = dir.join("mesh.ply");
    let out = nsr()
        .args(["mesh", "--checkpoint", ckpt.to_str().unwrap(), "--resolution", "20", "--out", ply.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let head = std::fs::read(&ply).unwrap();
    assert!(head.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    // A box that cuts the sphere in half (the cloud is centred at x = 0.2) gives an open mesh, said so.
    let args = ["mesh", "--checkpoint", ckpt.to_str().unwrap(), "--resolution", "16", "--ascii", "--out"];
    let out = nsr()
        .args(args)
        .arg(ply.to_str().unwrap())
        .args(["--bounds", "0.2", "-1", "-1", "1", "1", "1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("open"), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(std::fs::read(&ply).unwrap().starts_with(b"ply\nformat ascii 1.0\n"));

    let json = dir.join("eval.json");
    let cloud = dir.join("sphere.xyz");
    let args = ["eval", "--checkpoint", ckpt.to_str().unwrap(), "--points", cloud.to_str().unwrap()];
    let out =
        nsr().args(args).args(["--start", "1", "--every", "2", "--json", json.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let e: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(e["reference_points"], 400);
    assert!(e["chamfer"]["chamfer"].as_f64().unwrap() > 0.0);
    std::fs::remove_dir_all(dir).ok();
}

/// Asserts that `nsr` with `args` fails cleanly with a one-line error holding every needle.
fn fails_with(args: &[String], needles: &[&str]) {
    common::assert_one_line_error(&run(args), args, needles);
}

#[test]
fn bad_clouds_and_settings_are_one_line_errors() {
    let dir = scratch("bad");
    std::fs::write(dir.join("empty.xyz"), "# nothing\n").unwrap();
    std::fs::write(dir.join("nan.xyz"), "0 0 0\n1 nan 0\n").unwrap();
    std::fs::write(dir.join("trunc.npz"), b"PK\x03\x04trunc").unwrap();
    let with = |extra: &[&str]| small_args(&dir, extra);
    fails_with(&with(&["data.point_cloud_path=empty.xyz"]), &["empty.xyz"]);
    fails_with(&with(&["data.point_cloud_path=nan.xyz"]), &["nan.xyz", "point 1"]);
    fails_with(&with(&["data.point_cloud_path=trunc.npz"]), &["trunc.npz"]);
    fails_with(&with(&["data.point_cloud_path=missing.npz"]), &["missing.npz"]);
    sphere_cloud(&dir);
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/bunny_pointcloud.npz");
    if bunny.is_file() {
        let data = format!("data.data_dir={}", bunny.parent().unwrap().display());
        fails_with(
            &with(&[&data, "data.point_cloud_path=bunny_pointcloud.npz", "data.npz_key=points"]),
            &["bunny_pointcloud.npz", "points", "verts"],
        );
    } else {
        eprintln!("SKIPPED the missing-npz-key case: {} not found", bunny.display());
    }
    fails_with(&with(&["training.lr=-1"]), &["training.lr", "> 0"]);
    fails_with(&with(&["training.bounds=[[1,0,0],[0,1,1]]"]), &["training.bounds"]);
    fails_with(&with(&["training.max_seconds=0"]), &["training.max_seconds"]);
    fails_with(&with(&["training.health_factor=1"]), &["training.health_factor", "> 1"]);
    fails_with(&with(&["training.health_window=0"]), &["training.health_window", ">= 1"]);
    fails_with(&with(&["implicit_function.append_distance=[9]"]), &["append_distance"]);
    fails_with(&with(&["+training.epochs=3"]), &["unknown field `epochs`"]);
    let nope = dir.join("nope");
    let out = nsr().args(["mesh", "--checkpoint", nope.to_str().unwrap(), "--out", "x.ply"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_diverging_run_stops_with_exit_code_3_and_keeps_its_last_checkpoint() {
    let dir = scratch("diverge");
    sphere_cloud(&dir);
    // Two good epochs leave a checkpoint at epoch 2.
    let out = run(&small_args(&dir, &["training.num_epochs=2", "training.render_interval=0"]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ckpt = dir.join("checkpoints/points/checkpoint.json");
    let before = std::fs::read(&ckpt).unwrap();
    // A learning rate of 1e3 on the 6 x 128 network overflows f32 within a few steps (each Adam step moves every
    // weight by ~lr; six layers of products of such weights exceed 3e38).
    let wide = ["implicit_function.n_layers_distance=6", "implicit_function.n_hidden_neurons_distance=128"];
    let mut args = small_args(&dir, &["training.num_epochs=20", "training.render_interval=0", "training.resume=true"]);
    args.extend(wide.iter().map(|s| s.to_string()));
    // The checkpoint was written by the 2 x 32 network: resuming the wide one is refused, naming the mismatch.
    let out = run(&[args.clone(), vec!["training.lr=1000".into()]].concat());
    common::assert_one_line_error(&out, &args, &["was trained with network"]);
    // So diverge the network the checkpoint holds (2 x 32 stays finite at 1e3, so 1e30 it is).
    let args = small_args(&dir, &["training.num_epochs=20", "training.render_interval=0", "training.resume=true"]);
    let out = run(&[args.clone(), vec!["training.lr=1e30".into()]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    let line = err.lines().last().unwrap();
    assert!(line.contains(": loss term `") && line.contains("is kept"), "{err}");
    // 400 training points in batches of 200: 4 steps in the 2 epochs before, so the resumed run counts on from 4.
    let step: u64 = line.split("diverged at step ").nth(1).and_then(|r| r.split(':').next()).unwrap().parse().unwrap();
    assert!(step > 4, "{line}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(std::fs::read(&ckpt).unwrap(), before, "the last good checkpoint is untouched");
    // It still loads and resumes at a sane rate.
    let out = run(&[args, vec!["training.num_epochs=3".into()]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("at epoch 2"), "{err}");
    assert_eq!(summary(&dir)["epochs"], 3);

    // Diverging before any checkpoint says so.
    let fresh = scratch("diverge-fresh");
    sphere_cloud(&fresh);
    let mut args = small_args(&fresh, &["training.lr=1000"]);
    args.extend(wide.iter().map(|s| s.to_string()));
    let out = run(&args);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("training diverged at pretraining step") && err.contains("no checkpoint"), "{err}");
    std::fs::remove_dir_all(dir).ok();
    std::fs::remove_dir_all(fresh).ok();
}

#[test]
fn a_loss_spike_warns_and_the_run_goes_on() {
    let dir = scratch("spike");
    sphere_cloud(&dir);
    let args = |extra: &[&str]| {
        small_args(&dir, &[&["training.render_interval=0", "training.checkpoint_interval=0"][..], extra].concat())
    };
    // 40 epochs of 2 steps: past the monitor's 50-step warm-up, and a normal run warns of nothing.
    let out = run(&args(&["training.num_epochs=40"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && !err.contains("warning"), "{err}");
    let s = summary(&dir);
    assert_eq!((s["warnings"].as_array().unwrap().len(), s["curve"].as_array().unwrap().len()), (0, 40), "{s}");
    // Two epochs resumed at a learning rate of 1 (1000x): Adam moves every weight by about 1 a step, so the second
    // step's eikonal term and gradient norm are hundreds of times their medians (measured: ~435x and ~480x).
    let out = run(&args(&["training.num_epochs=42", "training.resume=true", "training.lr=1"]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the spike does not stop the run: {err}");
    for term in ["eikonal", "gradient_norm"] {
        let line = err.lines().find(|l| l.starts_with("warning: step") && l.contains(term));
        assert!(line.is_some_and(|l| l.contains("training goes on")), "no `{term}` warning: {err}");
    }
    let warnings = summary(&dir)["warnings"].clone();
    let list = warnings.as_array().unwrap();
    assert_eq!(list.len(), 2, "one line per series: {warnings}");
    for w in list {
        let (step, ratio) = (w["step"].as_u64().unwrap(), w["ratio"].as_f64().unwrap());
        assert!(step > 80 && ratio >= 100.0, "{w}");
        assert!((ratio - w["value"].as_f64().unwrap() / w["median"].as_f64().unwrap()).abs() < 1e-3 * ratio, "{w}");
    }
    // Back at the normal rate the run goes on to its end, finite (a checkpoint holds only finite values) and
    // keeping the warnings of the whole run.
    let out = run(&args(&["training.num_epochs=46", "training.resume=true"]));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = summary(&dir);
    assert_eq!((s["epochs"].as_u64(), s["curve"].as_array().unwrap().len()), (Some(46), 46));
    assert_eq!(s["warnings"], warnings);
    assert!(s["losses"]["total"].as_f64().unwrap().is_finite());
    nsr_train::checkpoint::load_checkpoint(&common::points::checkpoints(&dir)).expect("finite, loadable");
    std::fs::remove_dir_all(dir).ok();
}
