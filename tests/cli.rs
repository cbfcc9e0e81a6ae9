//! The `nsr` binary end to end: a real render from a built-in config, and every kind of bad input giving a
//! one-line error that names the key, exit code 2 and no panic.

mod common;

use std::path::PathBuf;
use std::process::{Command, Output};

fn nsr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_nsr")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nsr-cli-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

/// Asserts that `nsr` with `args` fails cleanly with a one-line error holding every needle.
fn fails_with(args: &[&str], needles: &[&str]) {
    common::assert_one_line_error(&nsr(args), args, needles);
}

#[test]
fn torus_config_writes_gif_and_frames() {
    let out_dir = scratch("torus");
    let out = nsr(&["--config-name", "torus", "--out", out_dir.to_str().unwrap(), "data.image_size=[64,48]"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let gif = image::open(out_dir.join("part_1.gif")).unwrap();
    assert_eq!((gif.width(), gif.height()), (64, 48));
    let frames = std::fs::read_dir(out_dir.join("part_1")).unwrap().count();
    assert_eq!(frames, 20);
    // Frame 0 of the SPEC turntable shows the torus in the middle, rainbow-coloured, on black.
    let f0 = image::open(out_dir.join("part_1/frame_000.png")).unwrap().into_rgb8();
    assert_eq!(f0.get_pixel(0, 0).0, [0, 0, 0]);
    let lit = f0.pixels().filter(|p| p.0 != [0, 0, 0]).count();
    assert!(lit > 64 * 48 / 40 && lit < 64 * 48 / 5, "{lit} lit pixels");
    std::fs::remove_dir_all(out_dir).ok();
}

#[test]
fn composed_scene_renders() {
    let out_dir = scratch("composed");
    let out = nsr(&["--config-name", "composed", "--out", out_dir.to_str().unwrap(), "data.image_size=[32,32]"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out_dir.join("composed.gif").is_file());
    std::fs::remove_dir_all(out_dir).ok();
}

#[test]
fn bad_input_is_one_line_and_exit_code_2() {
    fails_with(&["--config-name", "nope"], &["unknown config `nope`", "built-in"]);
    fails_with(&["--config-name", "torus", "renderer.max_iter=3"], &["unknown key `renderer.max_iter`"]);
    fails_with(&["--config-name", "torus", "renderer.max_iters=abc"], &["renderer.max_iters", "invalid type"]);
    fails_with(&["--config-name", "torus", "renderer.max_iters=0"], &["renderer.max_iters", "1..=65535"]);
    fails_with(&["--config-name", "torus", "renderer.near=6"], &["renderer.far", "renderer.near"]);
    fails_with(&["--config-name", "torus", "implicit_function.sdf.radii.val=[1.0,-0.25]"], &["radii.val[1]", "> 0"]);
    fails_with(&["--config-name", "sphere", "implicit_function.sdf.radius.val=-1"], &["radius.val", "> 0"]);
    fails_with(&["--config-name", "torus", "data.image_size=[0,64]"], &["data.image_size"]);
    fails_with(&["--config-name", "torus", "implicit_function.sdf.type=cube"], &["unknown variant `cube`"]);
    fails_with(&["--config-name", "torus", "+renderer.extra=1"], &["renderer", "unknown field `extra`"]);
    fails_with(&["--config-name", "torus", "cameras=5"], &["unknown key `cameras`"]);
    fails_with(&["--config-name", "torus", "+cameras.focal=-2"], &["cameras.focal", "> 0"]);
    fails_with(&["--config-name", "composed", "implicit_function.sdf.radius=0"], &["implicit_function.sdf", "radius"]);
}

#[test]
fn malformed_config_file_is_reported_with_its_path() {
    let dir = scratch("malformed");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("broken.yaml"), "type: render\ndata: [unclosed\n").unwrap();
    fails_with(&["--config-dir", dir.to_str().unwrap(), "--config-name", "broken"], &["broken.yaml", "malformed YAML"]);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn hostile_files_and_overrides_are_one_line_errors_with_exit_code_2() {
    let dir = scratch("hostile");
    std::fs::create_dir_all(&dir).unwrap();
    let d = dir.to_str().unwrap();
    // A point cloud whose header claims 1e12 points: refused before any allocation.
    let header = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 3), }\n";
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    npy.extend((header.len() as u16).to_le_bytes());
    npy.extend(header.as_bytes());
    std::fs::write(dir.join("huge.npy"), npy).unwrap();
    let data = format!("data.data_dir={d}");
    fails_with(&["--config-name", "points", &data, "data.point_cloud_path=huge.npy"], &["huge.npy", "truncated"]);
    // A checkpoint sidecar that is not JSON, for each command that reads one.
    let ckpt = dir.join("ckpt");
    std::fs::create_dir_all(&ckpt).unwrap();
    std::fs::write(ckpt.join("checkpoint.json"), b"{\"format\": \"nsr-checkpoint\", \"version\": 2, \"weights\"")
        .unwrap();
    let c = ckpt.to_str().unwrap();
    fails_with(&["mesh", "--checkpoint", c, "--out", &format!("{d}/m.ply")], &["checkpoint.json"]);
    let t = format!("{d}/transforms.json");
    std::fs::write(&t, "{\"camera_angle_x\": 0.6, \"frames\": []}").unwrap();
    fails_with(&["render", "--checkpoint", c, "--transforms", &t, "--out", d], &["checkpoint.json"]);
    // A dataset whose transforms file nests 100 000 levels deep: skipped without a stack overflow, and the file
    // reported for what it lacks.
    std::fs::create_dir_all(dir.join("deep")).unwrap();
    let deep = format!("{{\"ignored\": {}{}, \"camera_angle_x\": 0.6}}", "[".repeat(100_000), "]".repeat(100_000));
    std::fs::write(dir.join("deep/transforms_train.json"), deep).unwrap();
    fails_with(
        &["--config-name", "volsdf", "--out", d, &data, "data.dataset_path=deep"],
        &["transforms_train.json", "missing `frames`"],
    );
    // A config of a billion laughs (nine levels of ten aliases each) is refused, not expanded.
    let mut yaml = String::from("type: render\na0: &a0 [x, x, x, x, x, x, x, x, x, x]\n");
    for k in 1..9 {
        yaml += &format!("a{k}: &a{k} [{}]\n", vec![format!("*a{}", k - 1); 10].join(", "));
    }
    std::fs::write(dir.join("laughs.yaml"), yaml).unwrap();
    fails_with(&["--config-dir", d, "--config-name", "laughs"], &["laughs.yaml"]);
    // An override holding a newline stays one line, shown escaped.
    fails_with(&["--config-name", "torus", "renderer.max_iters=1\n2"], &["renderer.max_iters"]);
    fails_with(&["--config-name", "torus", "renderer.max\niters=2"], &["max\\niters"]);
    std::fs::remove_dir_all(dir).ok();
}
