//! Hostile rays at a unit sphere: grazing, from inside and on the surface, along an axis, and with zero, NaN,
//! infinite or denormal directions, sphere-traced (through a one-pixel camera) and volume-rendered.

use super::{Outcome, Row, finite, push};
use nsr_render::volume::{DensityKind, SdfField, VolumeSettings, render_rays};
use nsr_render::{Camera, Ray, TraceSettings, trace};
use nsr_sdf::Vec3;
use nsr_sdf::primitives::Sphere;

/// A one-pixel camera whose single ray is `origin + t dir` (the pixel centre is the optical axis).
fn ray_camera(origin: Vec3, dir: Vec3) -> nsr_render::Result<Camera> {
    let up = if dir.z.abs() > 0.9 * dir.norm() { Vec3::x() } else { Vec3::z() };
    Camera::look_at(origin, origin + dir, up, 1.0, 1, 1)
}

fn ray_case(origin: Vec3, dir: Vec3) -> Outcome {
    let sphere = Sphere::new(Vec3::zeros(), 1.0);
    // Volume rendering takes rays directly: a zero or NaN direction must give a finite pixel (a miss).
    let settings = VolumeSettings {
        n_pts_per_ray: 32,
        n_importance: 16,
        min_depth: 0.0,
        max_depth: 8.0,
        density: DensityKind::VolSdf { alpha: 100.0, beta: 1e-4 },
        ..VolumeSettings::default()
    };
    let field = SdfField::new(sphere, [1.0; 3], f32::INFINITY);
    let v = render_rays(&field, &[Ray { origin, dir }], &settings);
    if !(finite(v.colour[0].iter().copied()) && v.depth[0].is_finite() && v.opacity[0].is_finite()) {
        return Outcome::Broken(format!(
            "volume pixel {:?} depth {} opacity {}",
            v.colour[0], v.depth[0], v.opacity[0]
        ));
    }
    let volume = format!("volume opacity {:.3}", v.opacity[0]);
    match ray_camera(origin, dir) {
        Err(e) => Outcome::Refused(format!("sphere tracing: {e}; {volume}")),
        Ok(camera) => {
            let settings = TraceSettings { far: 10.0, max_iters: 256, ..TraceSettings::default() };
            let image = trace(&sphere, &camera, &settings);
            match image.point(0, 0) {
                Some(p) if !finite([p.x, p.y, p.z]) => Outcome::Broken(format!("hit {p:?}")),
                Some(p) => Outcome::Finite(format!("hit at |p| = {:.6}; {volume}", p.norm())),
                None => Outcome::Finite(format!("miss; {volume}")),
            }
        }
    }
}

pub(super) fn cases(rows: &mut Vec<Row>) {
    const AREA: &str = "rays (unit sphere)";
    const CHECKED: &str = "sphere-traced hit finite or a clear refusal; volume pixel finite";
    let cases = [
        ("grazing, 1e-6 inside the silhouette", Vec3::new(-4.0, 0.999_999, 0.0), Vec3::x()),
        ("tangent", Vec3::new(-4.0, 1.0, 0.0), Vec3::x()),
        ("grazing, 1e-6 outside", Vec3::new(-4.0, 1.000_001, 0.0), Vec3::x()),
        ("origin inside, at the centre", Vec3::zeros(), Vec3::x()),
        ("origin inside, near the surface", Vec3::new(0.0, 0.0, 0.999), Vec3::new(0.6, 0.0, 0.8)),
        ("origin on the surface, leaving", Vec3::new(1.0, 0.0, 0.0), Vec3::x()),
        ("origin on the surface, entering", Vec3::new(1.0, 0.0, 0.0), -Vec3::x()),
        ("along an axis (two zero components)", Vec3::new(0.0, 0.0, 4.0), -Vec3::z()),
        ("along an axis, missing", Vec3::new(2.0, 0.0, 4.0), -Vec3::z()),
        ("zero-length direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::zeros()),
        ("NaN direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(f32::NAN, 0.0, 0.0)),
        ("infinite direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(f32::INFINITY, 0.0, 0.0)),
        ("denormal direction", Vec3::new(-4.0, 0.0, 0.0), Vec3::new(1e-40, 0.0, 0.0)),
        ("NaN origin", Vec3::new(f32::NAN, 0.0, 0.0), Vec3::x()),
    ];
    for (name, origin, dir) in cases {
        push(rows, AREA, name.to_string(), CHECKED, || ray_case(origin, dir));
    }
}
