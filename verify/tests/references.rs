//! The sphere tracer against the committed reference fixtures (closed form, trimesh + embree, Mitsuba 3), one
//! test per view, for both ways of building a scene's field. Fixtures: `verify/refs/regenerate.sh`
//! (`NSR_VERIFY_FIXTURES=DIR` checks a freshly generated set instead). Tolerances: `verify/src/tolerance.rs`.
//! `cargo test -p nsr-verify --test references -- --nocapture` prints each view's table.

use nsr_render::{Camera, trace};
use nsr_verify::compare::{self, check_frame, settings};
use nsr_verify::fixture::{ViewFixture, default_dir, scenes_json};
use nsr_verify::spec::{Build, ScenesFile};
use nsr_verify::{Row, table};
use std::path::PathBuf;

fn root() -> PathBuf {
    std::env::var_os("NSR_VERIFY_FIXTURES").map(PathBuf::from).unwrap_or_else(default_dir)
}

fn load(view: &str) -> (ViewFixture, ScenesFile) {
    let fixture = ViewFixture::load(&root().join(view)).expect("fixture (run verify/refs/regenerate.sh)");
    (fixture, ScenesFile::load(&scenes_json()).expect("scenes.json"))
}

fn check(view: &str) {
    let (fixture, scenes) = load(view);
    let mut rows = Vec::new();
    for build in [Build::Ops, Build::Bvh] {
        rows.extend(compare::check_view(&fixture, &scenes, build).expect("comparison"));
    }
    print!("{}", table(&rows));
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.pass).collect();
    assert!(failed.is_empty(), "{view}: {} comparisons failed:\n{}", failed.len(), table(&rows));
    // Every quantity is compared on enough pixels to mean something.
    assert!(rows.iter().all(|r| r.compared >= 100), "{view}: a comparison saw too few pixels");
}

macro_rules! views {
    ($($name:ident),* $(,)?) => { $( #[test] fn $name() { check(stringify!($name)); } )* };
}

views!(
    sphere_spec,
    sphere_close,
    sphere_nerf,
    torus_spec,
    torus_close,
    torus_nerf,
    box_spec,
    box_close,
    box_nerf,
    composed_spec,
    composed_close,
    composed_nerf,
);

#[test]
fn every_committed_view_has_a_test() {
    let scenes = ScenesFile::load(&scenes_json()).unwrap();
    let names: Vec<&str> = scenes.views.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "sphere_spec",
            "sphere_close",
            "sphere_nerf",
            "torus_spec",
            "torus_close",
            "torus_nerf",
            "box_spec",
            "box_close",
            "box_nerf",
            "composed_spec",
            "composed_close",
            "composed_nerf"
        ]
    );
    for name in names {
        assert!(root().join(name).join("note.json").is_file(), "{name}: no fixture");
    }
}

/// The comparisons have teeth: a sphere grown by 1e-4 (3x the band of tessellation error plus eps) fails the
/// hit-distance checks against every reference.
#[test]
fn a_slightly_larger_sphere_fails() {
    let (fixture, _) = load("sphere_close");
    let camera = fixture.camera().unwrap();
    let grown = nsr_sdf::primitives::Sphere::new(nsr_sdf::Vec3::zeros(), 1.0 + 1e-4);
    let rows = check_frame(&fixture, &trace(&grown, &camera, &settings()), Build::Ops).unwrap();
    for r in rows.iter().filter(|r| r.quantity == "t" || r.quantity == "depth") {
        assert!(!r.pass && r.failures > 100, "{r:?}");
    }
}

/// A camera mirrored left to right (Mitsuba's camera frame has +x to the image's left: the classic slip) fails.
#[test]
fn a_mirrored_camera_fails() {
    let (fixture, scenes) = load("composed_close");
    let camera = fixture.camera().unwrap();
    let w = camera.width as f32;
    let mirrored = Camera { corner: camera.corner + camera.du * w, du: -camera.du, ..camera };
    let field = scenes.scene(&fixture.note.scene).unwrap().field(Build::Ops).unwrap();
    let rows = check_frame(&fixture, &trace(&field, &mirrored, &settings()), Build::Ops).unwrap();
    assert!(rows.iter().all(|r| !r.pass), "{}", table(&rows));
}

/// Rays through pixel corners instead of centres (a half-pixel shift) fail the hit masks at the silhouettes.
#[test]
fn a_half_pixel_shift_fails() {
    let (fixture, scenes) = load("torus_close");
    let camera = fixture.camera().unwrap();
    let shifted = Camera { corner: camera.corner - (camera.du + camera.dv) * 0.5, ..camera };
    let field = scenes.scene(&fixture.note.scene).unwrap().field(Build::Bvh).unwrap();
    let rows = check_frame(&fixture, &trace(&field, &shifted, &settings()), Build::Bvh).unwrap();
    let t_rows: Vec<&Row> = rows.iter().filter(|r| r.quantity == "t").collect();
    assert!(t_rows.iter().all(|r| !r.pass && r.failures > 10), "{}", table(&rows));
}

/// A hit/miss disagreement counts as a failure outside the near-silhouette band and is exempted (and counted)
/// inside it.
#[test]
fn mask_disagreements_are_exempt_only_inside_the_band() {
    let (mut fixture, scenes) = load("sphere_close");
    let frame = compare::trace_view(&fixture, &scenes, Build::Ops).unwrap();
    let w = fixture.note.width;
    let k = (0..frame.t.len()).find(|&k| frame.t[k].is_finite()).unwrap();
    let (j, i) = (k / w, k % w);
    fixture.t_trimesh[[j, i]] = f32::INFINITY;
    let trimesh_row = |f: &ViewFixture| {
        check_frame(f, &frame, Build::Ops).unwrap().into_iter().find(|r| r.reference == "trimesh+embree").unwrap()
    };
    let row = trimesh_row(&fixture);
    assert!(!row.pass && row.failures == 1 && row.exempt == 0, "{row:?}");
    fixture.margin[[j, i]] = 0.0;
    let row = trimesh_row(&fixture);
    assert!(row.pass && row.exempt == 1 && row.band >= 1, "{row:?}");
}
