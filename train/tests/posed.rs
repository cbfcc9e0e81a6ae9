//! Posed-image datasets: tiny NeRF-synthetic folders written to a temp dir with known poses and PNGs, loaded back
//! through `PosedDataset::load`; and the shared lego scene when it is present.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Rotation3, Translation3, Vector3};
use nsr_render::Camera;
use nsr_train::data::posed::{PosedDataset, PosedOptions, load_cameras};
use rand::SeedableRng;
use rand_pcg::Pcg64;

const ANGLE: f64 = 0.6911112070083618; // the lego's camera_angle_x

/// Camera-to-world of a camera on a circle of radius 4 at height 1 looking at the origin (OpenGL: -z forward):
/// the poses of a turntable dataset, different for each `k`.
fn orbit_pose(k: usize) -> [[f64; 4]; 4] {
    let t = k as f64 * 0.7 + 0.3;
    let eye = Vector3::new(4.0 * t.cos(), 4.0 * t.sin(), 1.0);
    let rot = Rotation3::face_towards(&-eye, &Vector3::z()); // maps +z to -eye: the camera's -z looks at 0
    let m: Matrix4<f64> = Translation3::from(eye).to_homogeneous() * rot.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn matrix_json(m: &[[f64; 4]; 4]) -> serde_json::Value {
    serde_json::json!(m)
}

/// Writes `transforms_<split>.json` listing `frames` as (file_path, transform_matrix JSON).
fn write_json(dir: &Path, split: &str, frames: &[(String, serde_json::Value)]) -> PathBuf {
    let frames: Vec<_> = frames
        .iter()
        .map(|(p, m)| serde_json::json!({ "file_path": p, "rotation": 0.0126, "transform_matrix": m }))
        .collect();
    let path = dir.join(format!("transforms_{split}.json"));
    std::fs::write(&path, serde_json::json!({ "camera_angle_x": ANGLE, "frames": frames }).to_string()).unwrap();
    path
}

/// A dataset of `n` orbit views `./train/r_<k>` (no extension in the JSON, as the real files), each image drawn
/// by `pixel(k, x, y)` at `w x h`.
fn dataset(n: usize, w: u32, h: u32, pixel: impl Fn(usize, u32, u32) -> [u8; 4]) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("train")).unwrap();
    let frames: Vec<_> = (0..n)
        .map(|k| {
            let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(pixel(k, x, y)));
            img.save(tmp.path().join(format!("train/r_{k}.png"))).unwrap();
            (format!("./train/r_{k}"), matrix_json(&orbit_pose(k)))
        })
        .collect();
    let json = write_json(tmp.path(), "train", &frames);
    (tmp, json)
}

fn load(dir: &Path, options: PosedOptions) -> PosedDataset {
    PosedDataset::load(dir, &options).unwrap_or_else(|e| panic!("{e}"))
}

fn at_size(w: usize, h: usize) -> PosedOptions {
    PosedOptions { image_size: [w, h], ..Default::default() }
}

/// A colourful opaque test pattern, different per view.
fn pattern(k: usize, x: u32, y: u32) -> [u8; 4] {
    [(x * 30 + k as u32) as u8, (y * 40) as u8, ((x + y) * 10) as u8, 255]
}

#[test]
fn poses_alone_give_the_datasets_cameras() {
    let (tmp, json) = dataset(3, 8, 6, pattern);
    let data = load(tmp.path(), at_size(5, 4));
    let cameras = load_cameras(&json, [5, 4]).unwrap();
    assert_eq!(cameras.len(), 3);
    for view in data.train_views() {
        assert_eq!(&cameras[view.file_index()], view.camera());
    }
    // Rendering needs no image: without `file_path` and with the images gone the poses still load.
    let frames: Vec<_> = (0..2).map(|k| serde_json::json!({ "transform_matrix": orbit_pose(k) })).collect();
    std::fs::write(&json, serde_json::json!({ "camera_angle_x": ANGLE, "frames": frames }).to_string()).unwrap();
    std::fs::remove_dir_all(tmp.path().join("train")).unwrap();
    assert_eq!(load_cameras(&json, [5, 4]).unwrap()[..], cameras[..2]);
    // Bad poses and sizes are the loader's one-line errors, naming the file.
    let j = json.display();
    let e = load_cameras(&json, [0, 4]).unwrap_err().to_string();
    assert_eq!(e, format!("{j}: option `image_size`: expected [width, height] of at least 1x1, got 0x4"));
    let singular = serde_json::json!({ "camera_angle_x": ANGLE, "frames": [{ "transform_matrix": [[1,0,0,0],[2,0,0,0],[0,0,1,4],[0,0,0,1]] }] });
    std::fs::write(&json, singular.to_string()).unwrap();
    let e = load_cameras(&json, [5, 4]).unwrap_err().to_string();
    assert_eq!(e, format!("{j}: frame 0: transform_matrix rotation part is not invertible (determinant 0)"));
    let missing = tmp.path().join("transforms_val.json");
    assert!(
        load_cameras(&missing, [5, 4])
            .unwrap_err()
            .to_string()
            .starts_with(&format!("{}: cannot read", missing.display()))
    );
}

#[test]
fn rays_are_the_nerf_cameras_at_the_target_size() {
    let (tmp, _) = dataset(3, 8, 6, pattern);
    let (w, h) = (5, 4); // anisotropic resampling: 8 -> 5 across, 6 -> 4 down
    let data = load(tmp.path(), at_size(w, h));
    assert_eq!(data.image_size(), [w, h]);
    assert_eq!(data.camera_angle_x(), ANGLE as f32);
    for view in data.train_views() {
        let pose = orbit_pose(view.file_index());
        let c2w = Matrix4::from_fn(|r, c| pose[r][c] as f32);
        let cam = Camera::from_nerf(&c2w, ANGLE as f32, w, h).unwrap();
        assert_eq!(view.camera(), &cam);
        let rays = view.rays();
        assert_eq!(rays.len(), w * h);
        let focal = 0.5 * w as f64 / (0.5 * ANGLE).tan();
        for j in 0..h {
            for i in 0..w {
                let p = j * w + i;
                let ray = cam.ray(i, j);
                assert_eq!(rays.origins.row(p).to_vec(), ray.origin.as_slice(), "origin of pixel ({i}, {j})");
                assert_eq!(rays.directions.row(p).to_vec(), ray.dir.as_slice(), "direction of pixel ({i}, {j})");
                assert_eq!((rays.views[p], rays.pixels[p]), (view.file_index(), p));
                assert_eq!(rays.colors.row(p).to_vec(), view.image()[3 * p..3 * p + 3]);
                // SPEC section 2 in f64, independently of the camera's affine form. Tolerance: the f32 camera
                // rounds the pose and accumulates corner + (i + 0.5) du + (j + 0.5) dv over terms of size <= 1,
                // a few ulps (1e-7 each) before normalising; 2e-6 leaves a margin of about 4.
                let local =
                    [(i as f64 + 0.5 - w as f64 / 2.0) / focal, -(j as f64 + 0.5 - h as f64 / 2.0) / focal, -1.0];
                let d: Vec<f64> = (0..3).map(|r| (0..3).map(|c| pose[r][c] * local[c]).sum()).collect();
                let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
                for k in 0..3 {
                    let got = rays.directions[(p, k)] as f64;
                    assert!((got - d[k] / norm).abs() < 2e-6, "pixel ({i}, {j}) axis {k}: {got} vs {}", d[k] / norm);
                    assert_eq!(rays.origins[(p, k)] as f64, (pose[k][3] as f32) as f64);
                }
            }
        }
    }
}

#[test]
fn constant_images_keep_their_constant_when_resampled() {
    let (tmp, _) = dataset(2, 9, 7, |_, _, _| [51, 153, 204, 255]);
    for (w, h) in [(4, 3), (16, 16), (9, 2)] {
        let data = load(tmp.path(), at_size(w, h));
        for view in data.train_views() {
            assert_eq!(view.image().len(), 3 * w * h);
            // The filter's weights are normalised to sum to one, so a constant returns up to the f32 rounding of
            // a short weighted sum (tens of terms, 1e-7 relative each): 1e-5 is loose.
            for px in view.image().chunks(3) {
                for (v, e) in px.iter().zip([51, 153, 204]) {
                    assert!((v - e as f32 / 255.0).abs() < 1e-5, "{px:?} at {w}x{h}");
                }
            }
            assert!(view.alpha().iter().all(|a| (a - 1.0).abs() < 1e-5));
        }
    }
}

#[test]
fn same_size_is_copied_bit_exactly_and_composited() {
    let px = |k: usize, x: u32, y: u32| [(x * 37 + y * 11) as u8, (k * 90) as u8, (y * 51) as u8, (x * 60 + y) as u8];
    let (tmp, _) = dataset(2, 4, 5, px);
    let background = [1.0, 0.5, 0.0];
    let data = load(tmp.path(), PosedOptions { image_size: [4, 5], background, ..Default::default() });
    for view in data.train_views() {
        for (p, (rgb, alpha)) in view.image().chunks(3).zip(view.alpha()).enumerate() {
            let v = px(view.file_index(), (p % 4) as u32, (p / 4) as u32);
            let a = v[3] as f32 / 255.0;
            let expect: Vec<f32> = (0..3).map(|k| (v[k] as f32 / 255.0) * a + (1.0 - a) * background[k]).collect();
            assert_eq!(rgb, expect, "pixel {p} of view {}", view.file_index());
            assert_eq!(*alpha, a);
        }
    }
}

#[test]
fn premultiplied_resampling_leaves_no_fringe_at_a_half_transparent_edge() {
    // Left half transparent over garbage red, right half opaque (0, 0.8, 0.2). Resampled 6 -> 3 across, the
    // middle pixel's centre lies on the edge and the symmetric kernel splits its weight evenly: alpha 1/2 and
    // colour (0, 0.4, 0.1) + background / 2. Straight-alpha filtering would put 0.25 of red there on black.
    let px = |_, x: u32, _| if x < 3 { [255, 0, 0, 0] } else { [0, 204, 51, 255] };
    let (tmp, _) = dataset(1, 6, 2, px);
    for (background, expect) in [([0.0; 3], [0.0, 0.4, 0.1]), ([1.0; 3], [0.5, 0.9, 0.6])] {
        let data = load(tmp.path(), PosedOptions { image_size: [3, 2], background, ..Default::default() });
        let view = &data.train_views()[0];
        for row in 0..2 {
            let m = row * 3 + 1;
            // Tolerance: f32 rounding of six normalised weights and of 204/255, about 1e-7 each.
            assert!((view.alpha()[m] - 0.5).abs() < 1e-6, "alpha {}", view.alpha()[m]);
            for (k, (got, e)) in view.image()[3 * m..3 * m + 3].iter().zip(expect).enumerate() {
                assert!((got - e).abs() < 1e-6, "background {background:?} channel {k}: {got} vs {e}");
            }
        }
        if background == [0.0; 3] {
            // On black the red plane is exactly zero: premultiplied, the garbage weighs nothing.
            assert!(view.image().chunks(3).all(|p| p[0] == 0.0), "red fringe: {:?}", view.image());
        }
    }
}

#[test]
fn composites_rgba_on_black_and_white_and_takes_rgb_as_opaque() {
    let (tmp, _) = dataset(1, 3, 3, |_, _, _| [255, 102, 0, 64]);
    let a = 64.0f32 / 255.0;
    let black = load(tmp.path(), at_size(3, 3));
    let white = load(tmp.path(), PosedOptions { image_size: [3, 3], background: [1.0; 3], ..Default::default() });
    assert_eq!(black.train_views()[0].image()[..3], [a, 0.4 * a, 0.0]);
    assert_eq!(white.train_views()[0].image()[..3], [a + (1.0 - a), 0.4 * a + (1.0 - a), 1.0 - a]);
    assert!(black.train_views()[0].alpha().iter().all(|&v| v == a));

    // An RGB file (and a file_path that already has its extension) is read as opaque.
    image::RgbImage::from_pixel(3, 3, image::Rgb([10, 20, 30])).save(tmp.path().join("train/rgb.png")).unwrap();
    write_json(tmp.path(), "test", &[("train/rgb.png".into(), matrix_json(&orbit_pose(0)))]);
    let rgb = load(tmp.path(), PosedOptions { split: "test".into(), image_size: [3, 3], ..Default::default() });
    assert_eq!(rgb.train_views()[0].image()[..3], [10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0]);
    assert!(rgb.train_views()[0].alpha().iter().all(|&v| v == 1.0));
    assert!(rgb.json_path().ends_with("transforms_test.json"));
}

#[test]
fn holdout_then_num_views_select_disjoint_seeded_sets() {
    let (tmp, _) = dataset(10, 2, 2, pattern);
    let options = |holdout_every, num_views, seed| PosedOptions {
        image_size: [2, 2],
        holdout_every,
        num_views,
        seed,
        ..Default::default()
    };
    let all = load(tmp.path(), options(None, None, 0));
    assert_eq!((all.frame_count(), all.train_views().len(), all.held_out_views().len()), (10, 10, 0));

    let held = load(tmp.path(), options(Some(3), None, 0));
    assert_eq!(held.selection().held_out, [0, 3, 6, 9]);
    assert_eq!(held.selection().train, [1, 2, 4, 5, 7, 8]);
    let files = |views: &[nsr_train::data::posed::PosedView]| views.iter().map(|v| v.file_index()).collect::<Vec<_>>();
    assert_eq!(files(held.train_views()), held.selection().train);
    assert_eq!(files(held.held_out_views()), held.selection().held_out);
    assert_eq!(held.view(6).unwrap().file_index(), 6);
    assert!(held.view(10).is_none());
    // The summary JSON a run writes.
    assert_eq!(serde_json::to_string(held.selection()).unwrap(), r#"{"train":[1,2,4,5,7,8],"held_out":[0,3,6,9]}"#);

    let drawn: Vec<Vec<usize>> =
        (0..6).map(|seed| load(tmp.path(), options(Some(3), Some(4), seed)).selection().train.clone()).collect();
    for train in &drawn {
        assert_eq!(train.len(), 4);
        assert!(train.iter().all(|i| i % 3 != 0), "drawn from the views not held out: {train:?}");
    }
    let again = load(tmp.path(), options(Some(3), Some(4), 2));
    assert_eq!(again.selection().train, drawn[2], "same seed, same views");
    assert_eq!(again.selection().held_out, [0, 3, 6, 9]);
    // 15 possible sets of 4 from 6: six seeds all drawing the same one would be a broken draw.
    assert!(drawn.iter().any(|t| *t != drawn[0]), "seeds give different views: {drawn:?}");
}

#[test]
fn batches_are_seeded_uniform_draws_over_training_pixels() {
    let (tmp, _) = dataset(6, 4, 3, pattern);
    let data = load(tmp.path(), PosedOptions { image_size: [4, 3], holdout_every: Some(2), ..Default::default() });
    let batch = |seed| data.sample(&mut Pcg64::seed_from_u64(seed), 500);
    let a = batch(7);
    assert_eq!(a, batch(7), "same seed, same batch");
    assert_ne!(a.pixels, batch(8).pixels, "another seed, another batch");
    assert_eq!((a.origins.dim(), a.directions.dim(), a.colors.dim(), a.len()), ((500, 3), (500, 3), (500, 3), 500));
    for r in 0..a.len() {
        assert!(data.selection().train.contains(&a.views[r]), "only training views: {}", a.views[r]);
        let view = data.view(a.views[r]).unwrap();
        let rays = view.rays();
        let p = a.pixels[r];
        assert_eq!(a.directions.row(r), rays.directions.row(p));
        assert_eq!(a.origins.row(r), rays.origins.row(p));
        assert_eq!(a.colors.row(r), rays.colors.row(p));
        // Unit directions: normalised in f32, so within a few ulps of 1.
        assert!((a.directions.row(r).dot(&a.directions.row(r)) - 1.0).abs() < 1e-6);
    }
    // Uniform over the 3 x 12 training pixels: 500 draws reach every one of the 36 (missing one has odds
    // 36 (35/36)^500, below 1e-4, and the seed is fixed anyway).
    let mut seen: Vec<(usize, usize)> = a.views.iter().copied().zip(a.pixels.iter().copied()).collect();
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), 36);
}

/// The error of loading `dir` with `options`, as its one line.
fn error(dir: &Path, options: PosedOptions) -> String {
    let e = PosedDataset::load(dir, &options).expect_err("expected an error").to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

#[test]
fn json_problems_name_the_file_and_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("transforms_train.json");
    let j = json.display();
    assert_eq!(
        error(tmp.path(), PosedOptions::default()),
        format!("{j}: cannot read: No such file or directory (os error 2)")
    );
    let pose = serde_json::to_string(&orbit_pose(0)).unwrap();
    let frame = |body: &str| format!(r#"{{"camera_angle_x": 0.69, "frames": [{{"file_path": "a", {body}}}]}}"#);
    let cases = [
        (
            "{\"camera_angle_x\": 0.69, \"frames\": [".to_string(),
            "malformed JSON: EOF while parsing a list at line 1 column 36",
        ),
        (r#"{"frames": []}"#.into(), "missing `camera_angle_x`"),
        (r#"{"camera_angle_x": 0.69}"#.into(), "missing `frames`"),
        (
            r#"{"camera_angle_x": 0.69, "frames": []}"#.into(),
            "`frames` is empty: a posed dataset needs at least one view",
        ),
        (
            r#"{"camera_angle_x": 4, "frames": []}"#.into(),
            "camera_angle_x must be a finite angle in (0, pi) radians, got 4",
        ),
        (
            format!(r#"{{"camera_angle_x": 0.69, "frames": [{{"transform_matrix": {pose}}}]}}"#),
            "frame 0: missing `file_path`",
        ),
        (frame(r#""rotation": 0"#), "frame 0: missing `transform_matrix`"),
        (frame(r#""transform_matrix": [[1,0,0],[0,1,0],[0,0,1]]"#), "frame 0: transform_matrix is 3x3, expected 4x4"),
        (
            frame(r#""transform_matrix": [[1,0,0,0],[0,1,0],[0,0,1,4],[0,0,0,1]]"#),
            "frame 0: transform_matrix is 4 rows of lengths [4, 3, 4, 4], expected 4x4",
        ),
        (
            frame(r#""transform_matrix": [[1,0,0,0],[0,1e39,0,0],[0,0,1,4],[0,0,0,1]]"#),
            "frame 0: transform_matrix entry (1, 1) = 1e39 is not finite as f32",
        ),
        (
            frame(r#""transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,4],[0,0,0.5,1]]"#),
            "frame 0: transform_matrix last row is [0.0, 0.0, 0.5, 1.0], expected [0, 0, 0, 1]",
        ),
        (
            frame(r#""transform_matrix": [[1,0,0,0],[2,0,0,0],[0,0,1,4],[0,0,0,1]]"#),
            "frame 0: transform_matrix rotation part is not invertible (determinant 0)",
        ),
    ];
    for (text, message) in cases {
        std::fs::write(&json, &text).unwrap();
        assert_eq!(error(tmp.path(), PosedOptions::default()), format!("{j}: {message}"), "for {text}");
    }
}

#[test]
fn option_problems_name_the_option_and_what_is_available() {
    let (tmp, json) = dataset(10, 2, 2, pattern);
    let j = json.display();
    let with = |holdout_every, num_views, image_size| PosedOptions {
        holdout_every,
        num_views,
        image_size,
        ..Default::default()
    };
    let cases = [
        (with(None, Some(0), [2, 2]), "option `num_views`: expected at least 1 (or none, for every view), got 0"),
        (
            with(Some(8), Some(9), [2, 2]),
            "option `num_views`: expected 1..=8 (the training views: 10 in the file, 2 held out), got 9",
        ),
        (
            with(None, Some(11), [2, 2]),
            "option `num_views`: expected 1..=10 (the training views: 10 in the file), got 11",
        ),
        (with(Some(0), None, [2, 2]), "option `holdout_every`: expected at least 2 (or none), got 0"),
        (
            with(Some(1), None, [2, 2]),
            "option `holdout_every`: 1 holds out every view, leaving nothing to train on (expected at least 2)",
        ),
        (with(None, None, [0, 128]), "option `image_size`: expected [width, height] of at least 1x1, got 0x128"),
        (
            with(None, None, [40_000, 1]),
            "option `image_size`: degenerate camera: image size must be in 1..=32768 per side, got 40000x1",
        ),
        (
            with(None, None, [10_000, 10_000]),
            "option `image_size`: expected at most 67108864 pixels per view, got 10000x10000",
        ),
    ];
    for (options, message) in cases {
        assert_eq!(error(tmp.path(), options), format!("{j}: {message}"));
    }
    let bad_split = PosedOptions { split: "training".into(), ..Default::default() };
    let expect = format!(
        "{}: option `split`: expected train, test or val, got \"training\"",
        tmp.path().join("transforms_training.json").display()
    );
    assert_eq!(error(tmp.path(), bad_split), expect);
    let val = error(tmp.path(), PosedOptions { split: "val".into(), ..Default::default() });
    assert!(val.ends_with("transforms_val.json: cannot read: No such file or directory (os error 2)"), "{val}");
}

#[test]
fn image_problems_name_the_image() {
    let (tmp, json) = dataset(4, 8, 6, pattern);
    let image = |k: usize| tmp.path().join(format!("train/r_{k}.png"));

    // Different sizes: the first file that differs, against the first view.
    image::RgbaImage::new(4, 4).save(image(2)).unwrap();
    image::RgbaImage::new(5, 5).save(image(3)).unwrap();
    assert_eq!(
        error(tmp.path(), PosedOptions::default()),
        format!("{}: image is 4x4, but {} is 8x6: all views must share a size", image(2).display(), image(0).display())
    );

    // A header claiming 100000 x 100000 pixels is refused before anything is decoded or allocated.
    let mut png = std::fs::read(image(0)).unwrap();
    common::claim_size(&mut png, 100_000, 100_000);
    std::fs::write(image(2), &png).unwrap();
    assert_eq!(
        error(tmp.path(), PosedOptions::default()),
        format!(
            "{}: image header claims 100000x100000 pixels, over the limit of 67108864 pixels per view",
            image(2).display()
        )
    );

    // Not an image at all.
    std::fs::write(image(2), b"not a png").unwrap();
    let e = error(tmp.path(), PosedOptions::default());
    assert!(e.starts_with(&format!("{}: cannot decode image: ", image(2).display())), "{e}");

    // Missing: named as the JSON writes it, with the frame and the JSON.
    std::fs::remove_file(image(2)).unwrap();
    assert_eq!(
        error(tmp.path(), PosedOptions::default()),
        format!(
            "{}: no such image (nor with .png appended), listed by frame 2 of {}",
            tmp.path().join("train/r_2").display(),
            json.display()
        )
    );
}

#[test]
fn lego_loads_at_128() {
    let Some(data_dir) = common::data_dir("lego_loads_at_128") else { return };
    let dir = data_dir.join("lego");
    if !dir.join("transforms_train.json").is_file() {
        eprintln!("skipped lego_loads_at_128: {} not found", dir.display());
        return;
    }
    let start = std::time::Instant::now();
    let data = load(&dir, at_size(128, 128));
    eprintln!("lego: 80 views loaded at 128x128 in {:.2} s", start.elapsed().as_secs_f64());
    assert_eq!(data.train_views().len(), 80);
    let (mut covered, mut pixels) = (0usize, 0usize);
    for view in data.train_views() {
        assert_eq!((view.image().len(), view.alpha().len()), (3 * 128 * 128, 128 * 128));
        assert!(view.image().iter().chain(view.alpha()).all(|v| (0.0..=1.0).contains(v)), "{}", view.path().display());
        covered += view.alpha().iter().filter(|&&a| a > 0.5).count();
        pixels += view.alpha().len();
    }
    // The lego fills a good part of every frame but not all of it; outside the model the files are transparent.
    let fraction = covered as f64 / pixels as f64;
    eprintln!("lego foreground fraction {fraction:.3}");
    assert!((0.1..0.6).contains(&fraction), "foreground fraction {fraction}");
    let held = load(&dir, PosedOptions { holdout_every: Some(8), ..at_size(128, 128) });
    assert_eq!((held.train_views().len(), held.held_out_views().len()), (70, 10));
}
