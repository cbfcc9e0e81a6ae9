//! Image training from the command line end to end, on data made here (no download): `nsr dataset` writes a
//! NeRF-synthetic folder of the torus config, tiny VolSDF and NeRF runs train on it, and `nsr render` and
//! `nsr eval` (`--transforms`, `--scene`) read their checkpoints; every kind of bad input is one line with exit
//! code 2.

mod common;

use common::images::{SIZE, dataset_args, training_args};
use common::{nsr, ok};
use nsr_render::{Camera, Shading, TraceSettings, rainbow, trace};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Torus;
use nsr_train::data::posed::{PosedDataset, PosedOptions};
use std::path::{Path, PathBuf};

fn fails_with(args: &[&str], needles: &[&str]) {
    common::assert_one_line_error(&nsr(args), args, needles);
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A tiny image-training run (see [`training_args`]); returns its checkpoint.
fn train(config: &str, data: &Path, out: &Path, network: &[&str]) -> PathBuf {
    let args = training_args(config, data, out, network);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    out.join("checkpoints/images")
}

#[test]
fn dataset_training_render_and_eval() {
    let root = std::env::temp_dir().join(format!("nsr-images-cli-{}", std::process::id()));
    std::fs::remove_dir_all(&root).ok();
    let data = root.join("torus");
    let out = ok(&dataset_args(&data).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.contains("wrote 8 training and 3 test views of 16x16"), "{out}");
    check_dataset(&data);

    // Geometric initialisation gives the tiny trunk a surface from the start (so depth, normals and a mesh exist
    // after a handful of steps); the NeRF has none.
    let volsdf = train(
        "volsdf",
        &data,
        &root.join("volsdf"),
        &[
            "training.init={type: geometric, radius: 1.0}",
            "training.mesh_resolution=16",
            "implicit_function.n_layers_distance=2",
            "implicit_function.n_hidden_neurons_distance=16",
            "implicit_function.n_hidden_neurons_color=16",
        ],
    );
    let nerf = train(
        "nerf",
        &data,
        &root.join("nerf"),
        &[
            "implicit_function.n_layers_xyz=2",
            "implicit_function.n_hidden_neurons_xyz=16",
            "implicit_function.append_xyz=[]",
            "implicit_function.n_hidden_neurons_dir=16",
        ],
    );
    // Hierarchical sampling in training, on both step paths: the coarse pass's weights place 8 more samples a ray.
    for skip in ["sampler.skip_empty=true", "sampler.skip_empty=false"] {
        let out = root.join("importance");
        let net = [
            "training.init={type: geometric, radius: 1.0}",
            "sampler.n_importance=8",
            skip,
            "implicit_function.n_layers_distance=2",
            "implicit_function.n_hidden_neurons_distance=16",
            "implicit_function.n_hidden_neurons_color=16",
        ];
        train("volsdf", &data, &out, &net);
        let summary = json(&out.join("part_3_summary.json"));
        assert!(summary["losses"]["total"].as_f64().unwrap().is_finite(), "{summary}");
    }
    check_fast(&root, &data);
    check_render(&root, &volsdf, &nerf, &data);
    check_eval(&root, &volsdf, &data);
    check_scene(&root, &volsdf, &nerf);
    check_bad_files(&root, &volsdf, &data);
    check_bad_training_input(&root, &data);
    std::fs::remove_dir_all(root).ok();
}

/// `volsdf_fast` (a hash grid of 4 levels, the coarse 2 learning, the others waiting for their start) trains,
/// renders and evaluates like `volsdf`; its waiting levels' table rows are still within their initial 1e-4.
fn check_fast(root: &Path, data: &Path) {
    let out = root.join("fast");
    let grid = [
        "training.mesh_resolution=16",
        "implicit_function.hash_grid.n_levels=4",
        "implicit_function.hash_grid.log2_hashmap_size=9",
        "implicit_function.hash_grid.base_resolution=4",
        "implicit_function.hash_grid.per_level_scale=2",
        "implicit_function.hash_grid.start_levels=2",
        "implicit_function.hash_grid.level_every_steps=1000000",
        "training.lr_warmup_steps=0",
        // The plumbing, not the recipe: a rate at which the tiny grid's sphere stays in the box for 24 steps.
        "training.lr=0.002",
        "training.num_epochs=4",
        "sampler.samples_per_step=1024",
    ];
    let ckpt = train("volsdf_fast", data, &out, &grid);
    let summary = json(&out.join("part_3_summary.json"));
    assert!(summary["held_out"]["psnr"].as_f64().unwrap().is_finite(), "{summary}");
    assert!(summary["mesh_triangles"].as_u64().unwrap() > 0, "{summary}");
    assert!(out.join("part_3_geometry.gif").is_file());
    let weights = nsr_train::checkpoint::load_checkpoint(&ckpt).unwrap().weights;
    let (shape, table) = &weights["encoding.table"];
    assert_eq!(shape, &[4 * 512, 2]);
    let largest =
        |rows: std::ops::Range<usize>| table[rows.start * 2..rows.end * 2].iter().fold(0f32, |m, v| m.max(v.abs()));
    assert!(largest(0..1024) > 1e-3, "the active levels learned");
    assert!(largest(1024..2048) <= 1e-4, "the waiting levels kept their initial values");
    let test = data.join("transforms_test.json");
    let renders = root.join("fast_renders");
    ok(&["render", "--checkpoint", s(&ckpt), "--transforms", s(&test), "--out", s(&renders)]);
    assert!(renders.join("0_normal.png").is_file() && renders.join("0_colour.png").is_file());
    let report = root.join("fast_eval.json");
    ok(&["eval", "--checkpoint", s(&ckpt), "--transforms", s(&test), "--json", s(&report)]);
    assert!(json(&report)["psnr"].as_f64().unwrap().is_finite());
}

/// Every impossible training value, and a dataset that cannot be used, stops before any work with one line naming
/// the key or file.
fn check_bad_training_input(root: &Path, data: &Path) {
    let data_dir = format!("data.data_dir={}", data.parent().unwrap().display());
    let dataset = format!("data.dataset_path={}", data.file_name().unwrap().to_str().unwrap());
    let out = root.join("bad");
    let run = |config: &str, extra: &[&str], needles: &[&str]| {
        let mut args = vec!["--config-name", config, "--out", s(&out), &data_dir, &dataset];
        args.extend(extra);
        fails_with(&args, needles);
    };
    run("volsdf", &["renderer.beta=0"], &["renderer.beta", "> 0"]);
    run("volsdf", &["renderer.alpha=-1"], &["renderer.alpha"]);
    run("volsdf_neus", &["renderer.s_value=0"], &["renderer.s_value", "> 0"]);
    run("volsdf", &["sampler.n_pts_per_ray=0"], &["sampler.n_pts_per_ray"]);
    run("volsdf", &["sampler.min_depth=6.0"], &["sampler.max_depth", "min_depth"]);
    run("volsdf", &["sampler.skip_below=2"], &["sampler.skip_below"]);
    run("volsdf", &["implicit_function.type=nerf"], &["implicit_function.type", "neural_surface"]);
    run("volsdf", &["data.num_views=100"], &["num_views", "100"]);
    run("volsdf", &["data.holdout_every=1"], &["holdout_every"]);
    run("volsdf", &["data.bounds=[[1,1,1],[0,0,0]]"], &["data.bounds"]);
    run("volsdf", &["training.normal_weight=0.5"], &["training.normal_weight"]);
    run("volsdf_fast", &["implicit_function.hash_grid.n_levels=0"], &["implicit_function.hash_grid.n_levels"]);
    run("volsdf_fast", &["implicit_function.hash_grid.start_levels=40"], &["hash_grid.start_levels"]);
    run("volsdf_fast", &["sampler.samples_per_step=3"], &["sampler.samples_per_step"]);
    run("volsdf_fast", &["training.checkpoint_every_steps=0"], &["training.checkpoint_every_steps", ">= 1"]);
    run("volsdf", &["data.dataset_path=no_such_folder"], &["no_such_folder", "transforms_train.json"]);
}

/// The folder is a NeRF-synthetic dataset of the torus: RGBA views whose alpha is the traced hit mask, and poses
/// that load back as look-at cameras of the SPEC VolSDF kind (radius 4, focal 2, up z, looking at the origin).
fn check_dataset(data: &Path) {
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let mut eyes = Vec::new();
    for (split, n) in [("train", 8), ("test", 3)] {
        let loaded = PosedDataset::load(
            data,
            &PosedOptions { split: split.into(), image_size: [16, 16], ..PosedOptions::default() },
        )
        .unwrap();
        let file = json(&data.join(format!("transforms_{split}.json")));
        assert_eq!(file["frames"].as_array().unwrap().len(), n);
        assert_eq!(file["frames"][1]["file_path"], format!("./{split}/r_1"));
        assert_eq!(loaded.train_views().len(), n);
        for view in loaded.train_views() {
            let png = image::open(view.path()).unwrap();
            assert_eq!((png.width(), png.height(), png.color()), (SIZE, SIZE, image::ColorType::Rgba8));
            let png = png.into_rgba8();
            let cam = view.camera();
            assert!((cam.eye.norm() - 4.0).abs() < 1e-5, "eye {:?}", cam.eye);
            eyes.push(cam.eye);
            // The camera the writer traced: a look-at camera from that eye. The file's pose gives its rays back
            // (f32 pose values written exactly; from_nerf's focal and corner round a few ulps of unit vectors).
            let traced = Camera::look_at(cam.eye, Vec3::zeros(), Vec3::z(), 2.0, 16, 16).unwrap();
            for j in 0..16 {
                for i in 0..16 {
                    let d = (cam.ray(i, j).dir - traced.ray(i, j).dir).amax();
                    assert!(d < 1e-6, "{split} view {}: ray ({i}, {j}) off by {d}", view.file_index());
                }
            }
            // Alpha is the tracer's hit mask of the torus from that camera (the config's tracer, 512 iterations;
            // `far` only needs to reach past the torus), colour black where it is 0 and elsewhere the config's rainbow lit by the
            // fixed key light, so the same point shades alike from every view.
            let settings = TraceSettings { far: 6.0, max_iters: 512, ..TraceSettings::default() };
            let frame = trace(&torus, &traced, &settings);
            let (light, albedo) = (Shading::default_lambert(), rainbow(Vec3::zeros()));
            let mut hits = 0;
            for (k, p) in png.pixels().enumerate() {
                let (i, j) = (k % 16, k / 16);
                let Some(hit) = frame.point(i, j) else {
                    assert_eq!(p.0, [0; 4], "{split} view {} pixel {k}", view.file_index());
                    continue;
                };
                let c = light.color(albedo(hit), frame.normal[k], -traced.ray(i, j).dir);
                let expected = [c.x, c.y, c.z].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
                assert_eq!(
                    p.0,
                    [expected[0], expected[1], expected[2], 255],
                    "{split} view {} pixel {k}",
                    view.file_index()
                );
                hits += 1;
            }
            assert!(hits > 0 && hits < 256, "the torus is in view: {hits} hits");
        }
    }
    // Every view is seen from its own place: no test view repeats a training view.
    for (a, e) in eyes.iter().enumerate() {
        assert!(eyes[a + 1..].iter().all(|f| (e - f).norm() > 1e-3), "two views share the eye {e:?}");
    }
}

/// Four PNGs per view (three for a NeRF), at the checkpoint's size or `--size`, identical when rendered twice.
fn check_render(root: &Path, volsdf: &Path, nerf: &Path, data: &Path) {
    let test = data.join("transforms_test.json");
    let dir = root.join("renders");
    let out = ok(&["render", "--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&dir)]);
    assert_eq!(out.lines().filter(|l| l.starts_with("view ")).count(), 3, "{out}");
    assert!(out.lines().last().unwrap().starts_with("rendered 3 views of 16x16 in "), "{out}");
    let mut covered = 0;
    for k in 0..3 {
        for (what, colour) in [("colour", 3), ("depth", 1), ("opacity", 1), ("normal", 3)] {
            let img = image::open(dir.join(format!("{k}_{what}.png"))).unwrap();
            assert_eq!((img.width(), img.height(), img.color().channel_count()), (SIZE, SIZE, colour), "{k} {what}");
        }
        // Depth and normal are black exactly where the opacity is at most one half (128 of 255 is above it).
        let depth = image::open(dir.join(format!("{k}_depth.png"))).unwrap().into_luma8();
        let opacity = image::open(dir.join(format!("{k}_opacity.png"))).unwrap().into_luma8();
        let normal = image::open(dir.join(format!("{k}_normal.png"))).unwrap().into_rgb8();
        for ((d, a), n) in depth.pixels().zip(opacity.pixels()).zip(normal.pixels()) {
            assert_eq!(d.0[0] == 0, a.0[0] <= 127, "depth {d:?} at opacity {a:?}");
            assert_eq!(n.0 == [0; 3], d.0[0] == 0, "normal {n:?} at depth {d:?}");
            covered += (d.0[0] > 0) as usize;
        }
    }
    assert!(covered > 0, "the initial sphere covers some pixels");
    // Deterministic: the same views again, byte for byte.
    let again = root.join("renders-again");
    ok(&["render", "--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&again)]);
    for k in 0..3 {
        for what in ["colour", "depth", "opacity", "normal"] {
            let f = format!("{k}_{what}.png");
            assert_eq!(std::fs::read(dir.join(&f)).unwrap(), std::fs::read(again.join(&f)).unwrap(), "{f}");
        }
    }
    let sized = root.join("renders-sized");
    ok(&["render", "--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&sized), "--size", "12", "10"]);
    assert_eq!(image::image_dimensions(sized.join("2_normal.png")).unwrap(), (12, 10));
    // The run's renderer and sampler keys can be overridden: on a white background every pixel with no opacity
    // at all is white, where the run's black background left it black.
    let white = root.join("renders-white");
    let args = ["--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&white)];
    ok(&[&["render"][..], &args, &["renderer.white_background=true"]].concat());
    let empty: Vec<(u32, u32)> = image::open(dir.join("0_opacity.png"))
        .unwrap()
        .into_luma8()
        .enumerate_pixels()
        .filter(|(_, _, a)| a.0[0] == 0)
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(!empty.is_empty(), "some pixels miss the initial sphere");
    let (on_black, on_white) = (
        image::open(dir.join("0_colour.png")).unwrap().into_rgb8(),
        image::open(white.join("0_colour.png")).unwrap().into_rgb8(),
    );
    for &(x, y) in &empty {
        assert_eq!((on_black.get_pixel(x, y).0, on_white.get_pixel(x, y).0), ([0; 3], [255; 3]), "({x}, {y})");
    }
    // A group longer than any ray is the whole ray (it used to overflow the march's buffer sizes).
    let whole = root.join("renders-whole-rays");
    let args_whole = ["--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&whole)];
    ok(&[&["render"][..], &args_whole, &["renderer.group_size=18446744073709551615"]].concat());
    for (bad, needles) in [
        ("data.image_size=[8,8]", &["data.image_size", "renderer.group_size", "how its networks were trained"][..]),
        ("renderer.type=nerf", &["renderer.type", "how its networks were trained"]),
        ("renderer.beta=0.01", &["renderer.beta", "how its networks were trained"]),
        ("renderer={group_size: 4}", &["renderer=", "how its networks were trained"]),
        ("sampler.skip_empty=false", &["sampler.skip_empty", "how its networks were trained"]),
        ("renderer.group_size=0", &["renderer.group_size", "> 0"]),
        ("sampler.n_pts_per_ray=100000000", &["sampler.n_pts_per_ray", "1..=65536"]),
    ] {
        fails_with(&[&["render"][..], &args, &[bad]].concat(), needles);
    }
    // A NeRF has no surface: no normal picture, and the summary says why.
    let plain = root.join("renders-nerf");
    let out = ok(&["render", "--checkpoint", s(nerf), "--transforms", s(&test), "--out", s(&plain)]);
    assert!(out.contains("no normals: a NeRF density has no surface"), "{out}");
    assert!(plain.join("0_depth.png").is_file() && !plain.join("0_normal.png").exists());
}

/// PSNR and SSIM per view and their means, deterministic, and a view against the checkpoint's own render of it
/// scores as its 8-bit rounding allows.
fn check_eval(root: &Path, volsdf: &Path, data: &Path) {
    let test = data.join("transforms_test.json");
    let report = root.join("eval.json");
    let out = ok(&["eval", "--checkpoint", s(volsdf), "--transforms", s(&test), "--json", s(&report)]);
    assert_eq!(out.lines().filter(|l| l.starts_with("view ") && l.contains("PSNR") && l.contains("SSIM")).count(), 3);
    assert!(out.lines().last().unwrap().starts_with("mean over 3 views: PSNR"), "{out}");
    let e = json(&report);
    let views = e["views"].as_array().unwrap();
    assert_eq!(views.len(), 3);
    let (mut psnr, mut ssim) = (0.0, 0.0);
    for (k, v) in views.iter().enumerate() {
        assert_eq!(v["index"], k);
        let (p, q) = (v["psnr"].as_f64().unwrap(), v["ssim"].as_f64().unwrap());
        assert!(p.is_finite() && p > 0.0 && (-1.0..=1.0).contains(&q), "{v}");
        (psnr, ssim) = (psnr + p / 3.0, ssim + q / 3.0);
    }
    assert!((e["psnr"].as_f64().unwrap() - psnr).abs() < 1e-12 && (e["ssim"].as_f64().unwrap() - ssim).abs() < 1e-12);
    // The surface thickness of every view that shows one: a spread of depths along rays, so positive and less
    // than the sampled depth range; the mean is over those views.
    let thick: Vec<f64> = views.iter().filter_map(|v| v["thickness"].as_f64()).collect();
    assert!(!thick.is_empty() && thick.iter().all(|&t| t > 0.0 && t < 4.0), "{views:?}");
    let mean = thick.iter().sum::<f64>() / thick.len() as f64;
    assert!((e["thickness"].as_f64().unwrap() - mean).abs() < 1e-12, "{e}");
    assert!(out.lines().last().unwrap().contains("surface thickness"), "{out}");
    assert_eq!(e["image_size"], serde_json::json!([16, 16]));
    // Rendering is deterministic, so a second evaluation gives the same numbers bit for bit.
    let again = root.join("eval-again.json");
    ok(&["eval", "--checkpoint", s(volsdf), "--transforms", s(&test), "--json", s(&again)]);
    assert_eq!(e["views"], json(&again)["views"]);
    // Evaluated with the renderer changed (a termination threshold of 0.5 ends rays early): other numbers.
    let early = root.join("eval-early.json");
    ok(&[
        "eval",
        "--checkpoint",
        s(volsdf),
        "--transforms",
        s(&test),
        "--json",
        s(&early),
        "renderer.termination_threshold=0.5",
    ]);
    assert_ne!(e["psnr"], json(&early)["psnr"]);
    assert_eq!(json(&early)["overrides"], serde_json::json!(["renderer.termination_threshold=0.5"]));

    // The checkpoint's own renders as the images of the same poses: each pixel is off by at most half an 8-bit
    // step, MSE <= (0.5 / 255)^2, so PSNR >= 54.15 dB; SSIM is then within ~1e-4 of 1.
    let own = root.join("own");
    std::fs::create_dir_all(&own).unwrap();
    let mut poses = json(&test);
    for (k, frame) in poses["frames"].as_array_mut().unwrap().iter_mut().enumerate() {
        frame["file_path"] = format!("../renders/{k}_colour").into();
    }
    std::fs::write(own.join("transforms_test.json"), poses.to_string()).unwrap();
    let own_report = root.join("own.json");
    ok(&[
        "eval",
        "--checkpoint",
        s(volsdf),
        "--transforms",
        s(&own.join("transforms_test.json")),
        "--json",
        s(&own_report),
    ]);
    for v in json(&own_report)["views"].as_array().unwrap() {
        assert!(v["psnr"].as_f64().unwrap() >= 54.15, "{v}");
        assert!(v["ssim"].as_f64().unwrap() > 0.999, "{v}");
    }
}

/// The Chamfer distance of the run's surface to the torus, beside its floor and the torus's size.
fn check_scene(root: &Path, volsdf: &Path, nerf: &Path) {
    let report = root.join("scene.json");
    let args =
        ["eval", "--checkpoint", s(volsdf), "--scene", "torus", "--resolution", "24", "--scene-resolution", "64"];
    let out = ok(&[&args[..], &["--json", s(&report)]].concat());
    assert!(out.starts_with("Chamfer ") && out.contains("against `torus` of size 3.5"), "{out}");
    let e = json(&report);
    let (c, floor) = (e["chamfer"]["chamfer"].as_f64().unwrap(), e["floor"].as_f64().unwrap());
    // The floor is the spacing of 10,000 samples on the torus's area (4 pi^2 R r = 9.87): about 0.016.
    assert!(floor > 0.005 && floor < 0.03, "floor {floor}");
    assert!(c.is_finite() && c > floor, "chamfer {c}, floor {floor}");
    // The torus's bounding box is [-1.25, 1.25]^2 x [-0.25, 0.25]: diagonal sqrt(12.75).
    assert!((e["scene_size"].as_f64().unwrap() - 12.75f64.sqrt()).abs() < 5e-3, "{e}");
    assert_eq!(e["samples"], 10_000);
    fails_with(&["eval", "--checkpoint", s(nerf), "--scene", "torus"], &[s(nerf), "NeRF", "no surface"]);
}

/// Bad transforms files, a missing image, checkpoints of the wrong kind, bad sizes.
fn check_bad_files(root: &Path, volsdf: &Path, data: &Path) {
    let bad = root.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    let render = |t: &Path, needles: &[&str]| {
        fails_with(&["render", "--checkpoint", s(volsdf), "--transforms", s(t), "--out", s(&bad)], needles)
    };
    let write = |name: &str, text: &str| {
        let p = bad.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let frame = |m: &str| format!(r#"{{"camera_angle_x": 0.9, "frames": [{{"transform_matrix": {m}}}]}}"#);
    render(&bad.join("transforms_none.json"), &["transforms_none.json", "cannot read"]);
    render(
        &write("transforms_cut.json", r#"{"camera_angle_x": 0.9, "frames": ["#),
        &["transforms_cut.json", "malformed JSON"],
    );
    render(
        &write("transforms_angle.json", r#"{"frames": []}"#),
        &["transforms_angle.json", "missing `camera_angle_x`"],
    );
    let singular = write("transforms_singular.json", &frame("[[1,0,0,0],[2,0,0,0],[0,0,1,4],[0,0,0,1]]"));
    render(&singular, &["transforms_singular.json", "frame 0", "not invertible"]);
    let huge = write("transforms_huge.json", &frame("[[1,0,0,0],[0,1e39,0,0],[0,0,1,4],[0,0,0,1]]"));
    render(&huge, &["transforms_huge.json", "frame 0", "not finite"]);
    let test = data.join("transforms_test.json");
    fails_with(
        &["render", "--checkpoint", s(volsdf), "--transforms", s(&test), "--out", s(&bad), "--size", "0", "0"],
        &["--size", "> 0"],
    );
    fails_with(
        &["render", "--checkpoint", s(&root.join("none")), "--transforms", s(&test), "--out", s(&bad)],
        &[s(&root.join("none"))],
    );

    // eval: a missing image names it and the frame that lists it; too small for SSIM; a wrongly named file.
    let gappy = root.join("gappy");
    std::fs::create_dir_all(gappy.join("test")).unwrap();
    std::fs::copy(&test, gappy.join("transforms_test.json")).unwrap();
    for k in [0, 2] {
        std::fs::copy(data.join(format!("test/r_{k}.png")), gappy.join(format!("test/r_{k}.png"))).unwrap();
    }
    let report = bad.join("e.json");
    let eval = |t: &Path, extra: &[&str], needles: &[&str]| {
        let args = [&["eval", "--checkpoint", s(volsdf), "--transforms", s(t), "--json", s(&report)][..], extra];
        fails_with(&args.concat(), needles)
    };
    eval(&gappy.join("transforms_test.json"), &[], &["r_1", "no such image", "frame 1"]);
    eval(&test, &["--size", "8", "8"], &["--size", "SSIM", "11x11"]);
    eval(&test, &["--size", "0", "16"], &["--size", "> 0"]);
    std::fs::create_dir_all(bad.join("val")).unwrap();
    let m = "[[1,0,0,0],[2,0,0,0],[0,0,1,4],[0,0,0,1]]";
    let val = bad.join("val/transforms_val.json");
    std::fs::write(
        &val,
        format!(r#"{{"camera_angle_x": 0.9, "frames": [{{"file_path": "a", "transform_matrix": {m}}}]}}"#),
    )
    .unwrap();
    eval(&val, &[], &["transforms_val.json", "frame 0", "not invertible"]);
    eval(&singular, &[], &["transforms_singular.json", "option `split`", "train, test or val"]);
    eval(&write("poses.json", "{}"), &[], &["poses.json", "transforms_<split>.json"]);
    eval(&bad.join("transforms_val.json"), &[], &["transforms_val.json", "cannot read"]);

    // Checkpoints of the wrong kind for the flag, named with what they are.
    let points = Path::new(env!("CARGO_MANIFEST_DIR")).join("train/tests/data/bunny_points");
    let cloud = write("cloud.xyz", "0 0 0\n1 0 0\n");
    fails_with(
        &["eval", "--checkpoint", s(&points), "--transforms", s(&test)],
        &["bunny_points", "a points checkpoint", "--points"],
    );
    fails_with(&["eval", "--checkpoint", s(&points), "--scene", "torus"], &["bunny_points", "a points checkpoint"]);
    fails_with(
        &["render", "--checkpoint", s(&points), "--transforms", s(&test), "--out", s(&bad)],
        &["bunny_points", "a points checkpoint"],
    );
    fails_with(
        &["eval", "--checkpoint", s(volsdf), "--points", s(&cloud)],
        &[s(volsdf), "image-training checkpoint", "--transforms"],
    );
    fails_with(&["eval", "--checkpoint", s(volsdf), "--scene", "volsdf"], &["config `volsdf`", "type: render"]);
    fails_with(&["eval", "--checkpoint", s(volsdf), "--scene", "nope"], &["unknown config `nope`"]);
}

#[test]
fn bad_flags_are_one_line_errors() {
    let out = std::env::temp_dir().join(format!("nsr-images-cli-flags-{}", std::process::id()));
    let o = s(&out);
    let dataset = |extra: &[&str], needles: &[&str]| {
        fails_with(&[&["dataset", "--config-name", "torus", "--out", o][..], extra].concat(), needles)
    };
    dataset(&["--views", "0"], &["--views", "at least 1"]);
    dataset(&["--test-views", "0"], &["--test-views", "at least 1"]);
    dataset(&["--size", "0", "0"], &["--size", "> 0"]);
    dataset(&["--radius", "0"], &["--radius", "> 0"]);
    dataset(&["--radius", "-2"], &["--radius", "> 0"]);
    dataset(&["--lowest-z", "1"], &["--lowest-z", "[-1, 1)"]);
    dataset(&["--lowest-z", "-1.5"], &["--lowest-z", "[-1, 1)"]);
    dataset(&["renderer.max_iters=0"], &["renderer.max_iters"]);
    dataset(&["implicit_function.sdf.radii.val=[1.0,-1.0]"], &["radii.val[1]", "> 0"]);
    fails_with(
        &["dataset", "--config-name", "volsdf", "--out", o],
        &["config `volsdf`", "type: render", "train_images"],
    );
    fails_with(&["dataset", "--config-name", "nope", "--out", o], &["unknown config `nope`"]);
    let ckpt = "train/tests/data/bunny_points";
    let one_of = ["exactly one of --points", "--transforms", "--scene"];
    fails_with(&["eval", "--checkpoint", ckpt], &[&one_of[..], &["got none"]].concat());
    fails_with(
        &["eval", "--checkpoint", ckpt, "--points", "a.xyz", "--scene", "torus"],
        &[&one_of[..], &["--points and --scene"]].concat(),
    );
    fails_with(
        &["eval", "--checkpoint", ckpt, "--points", "a.xyz", "--size", "4", "4"],
        &["--size", "--transforms only"],
    );
    fails_with(
        &["eval", "--checkpoint", ckpt, "--points", "a.xyz", "renderer.far=3"],
        &["renderer.far=3", "a --scene config or, with --transforms, to the checkpoint's renderer"],
    );
    assert!(!out.exists(), "nothing is written on bad input");
}
