//! Degenerate and huge cameras: refused with a clear error, or every ray unit and finite (and the image traced).

use super::{Grid, Outcome, Row, finite, push};
use nalgebra::Matrix4;
use nsr_render::{Camera, TraceSettings, trace};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Sphere;
use std::time::Instant;

fn camera_case(result: nsr_render::Result<Camera>, trace_all: bool) -> Outcome {
    let camera = match result {
        Ok(c) => c,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let (w, h) = (camera.width, camera.height);
    let corners = [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1), (w / 2, h / 2)];
    for (i, j) in corners {
        let r = camera.ray(i, j);
        if !(finite(r.origin.iter().copied()) && finite(r.dir.iter().copied()) && (r.dir.norm() - 1.0).abs() < 1e-5) {
            return Outcome::Broken(format!("ray ({i}, {j}) is {r:?}"));
        }
    }
    if !trace_all {
        return Outcome::Finite(format!("{w}x{h}: corner and centre rays unit and finite"));
    }
    let t0 = Instant::now();
    let image =
        trace(&Sphere::new(Vec3::zeros(), 1.0), &camera, &TraceSettings { far: 10.0, ..TraceSettings::default() });
    Outcome::Finite(format!("{w}x{h}: traced, {} hits in {:.1} s", image.hit_count(), t0.elapsed().as_secs_f64()))
}

pub(super) fn cases(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "cameras";
    const CHECKED: &str = "a clear refusal, or unit finite rays (and a traced image)";
    let eye = Vec3::new(0.0, -4.0, 1.0);
    let at = Vec3::zeros();
    let cases: Vec<(&str, nsr_render::Result<Camera>, bool)> = vec![
        ("eye equal to target", Camera::look_at(at, at, Vec3::z(), 1.5, 16, 16), false),
        ("up parallel to the view", Camera::look_at(Vec3::new(0.0, 0.0, 4.0), at, Vec3::z(), 1.5, 16, 16), false),
        ("up zero", Camera::look_at(eye, at, Vec3::zeros(), 1.5, 16, 16), false),
        ("focal 0", Camera::look_at(eye, at, Vec3::z(), 0.0, 16, 16), false),
        ("focal negative", Camera::look_at(eye, at, Vec3::z(), -1.0, 16, 16), false),
        ("focal NaN", Camera::look_at(eye, at, Vec3::z(), f32::NAN, 16, 16), false),
        ("eye NaN", Camera::look_at(Vec3::new(f32::NAN, 0.0, 0.0), at, Vec3::z(), 1.5, 16, 16), false),
        ("zero width", Camera::look_at(eye, at, Vec3::z(), 1.5, 0, 16), false),
        ("one pixel", Camera::look_at(eye, at, Vec3::z(), 1.5, 1, 1), true),
        ("one row of 4096", Camera::look_at(eye, at, Vec3::z(), 1.5, 4096, 1), true),
        ("8192x8192", Camera::look_at(eye, at, Vec3::z(), 1.5, 8192, 8192), grid == Grid::Full),
        ("65536 wide", Camera::look_at(eye, at, Vec3::z(), 1.5, 65536, 1), false),
        ("NeRF pose singular", Camera::from_nerf(&Matrix4::zeros(), 0.69, 16, 16), false),
        ("NeRF field of view pi", Camera::from_nerf(&Matrix4::identity(), std::f32::consts::PI, 16, 16), false),
    ];
    for (name, camera, trace_all) in cases {
        push(rows, AREA, name.to_string(), CHECKED, || camera_case(camera, trace_all));
    }
}
