//! Scene scale and offset: the sphere and the torus from 1e-3 to 1e3 in size and up to 1e4 from the origin, where
//! f32 cancels, sphere-traced (each hit's exact f64 distance measured), volume-rendered, and encoded.

use super::{Grid, Outcome, Row, finite, push};
use nsr_autodiff::ndarray::Array2;
use nsr_render::volume::{DensityKind, SdfField, VolumeSettings, render_rays};
use nsr_render::{Camera, Ray, TraceSettings, trace};
use nsr_sdf::primitives::{Sphere, Torus};
use nsr_sdf::{Sdf, Vec3};
use nsr_train::model::Harmonic;

/// The exact distance, in f64, from `p` to the torus of radii `major`, `minor` around the z axis through `c`.
fn torus_distance(p: [f64; 3], c: [f64; 3], major: f64, minor: f64) -> f64 {
    let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
    ((x.hypot(y) - major).hypot(z)) - minor
}

fn sphere_distance(p: [f64; 3], c: [f64; 3], r: f64) -> f64 {
    ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt() - r
}

/// Traces a 24 x 24 view of the shape at `scale` centred `offset` from the origin, with `eps` and `far` scaled;
/// every hit finite, and its exact (f64) distance to the surface measured in units of `scale`.
fn scale_case(torus: bool, scale: f32, offset: f32) -> Outcome {
    let c = Vec3::repeat(offset / 3f32.sqrt());
    let c64 = [c.x as f64, c.y as f64, c.z as f64];
    let (major, minor) = (0.7 * scale, 0.25 * scale);
    let shape: Box<dyn Sdf> =
        if torus { Box::new(Torus::new(c, major, minor)) } else { Box::new(Sphere::new(c, scale)) };
    let exact = |p: Vec3| {
        let p = [p.x as f64, p.y as f64, p.z as f64];
        if torus { torus_distance(p, c64, major as f64, minor as f64) } else { sphere_distance(p, c64, scale as f64) }
    };
    let eye = c + Vec3::new(0.5, -3.0, 2.0) * scale;
    let camera = match Camera::look_at(eye, c, Vec3::z(), 1.5, 24, 24) {
        Ok(cam) => cam,
        Err(e) => return Outcome::Refused(e.to_string()),
    };
    let settings = TraceSettings { near: 0.0, far: 8.0 * scale, max_iters: 256, eps: 1e-5 * scale, batch_rays: 4096 };
    let image = trace(shape.as_ref(), &camera, &settings);
    let mut worst = 0.0f64;
    let mut hits = 0;
    for j in 0..24 {
        for i in 0..24 {
            if let Some(p) = image.point(i, j) {
                if !finite([p.x, p.y, p.z]) {
                    return Outcome::Broken(format!("hit ({i}, {j}) is {p:?}"));
                }
                worst = worst.max(exact(p).abs() / scale as f64);
                hits += 1;
            }
        }
    }
    // The volume renderer on the same shape, its fringe scaled with it.
    let vsettings = VolumeSettings {
        n_pts_per_ray: 48,
        min_depth: 0.5 * scale,
        max_depth: 8.0 * scale,
        density: DensityKind::VolSdf { alpha: 10.0 / scale, beta: 0.05 * scale },
        ..VolumeSettings::default()
    };
    if let Err(e) = vsettings.validate() {
        return Outcome::Refused(e.to_string());
    }
    let field = SdfField::new(shape, [0.5; 3], f32::INFINITY);
    let rays: Vec<Ray> = (0..24).map(|k| camera.ray(k, 12)).collect();
    let v = render_rays(&field, &rays, &vsettings);
    if !(finite(v.opacity.iter().copied()) && finite(v.depth.iter().copied())) {
        return Outcome::Broken("volume opacity or depth not finite".into());
    }
    // The harmonic encoding at these coordinates (the networks' input).
    let pts = Array2::from_shape_fn((4, 3), |(k, d)| c[d] + (k as f32 - 1.5) * scale);
    let enc = Harmonic { freqs: 6 }.encode(pts.view());
    if !finite(enc.iter().copied()) {
        return Outcome::Broken("harmonic encoding not finite".into());
    }
    let volume_hits = v.opacity.iter().filter(|&&o| o > 0.5).count();
    Outcome::Finite(format!(
        "{hits}/576 traced hits, worst |d| {worst:.1e} x scale; volume: {volume_hits}/24 opaque rays; encoding finite"
    ))
}

pub(super) fn cases(grid: Grid, rows: &mut Vec<Row>) {
    const AREA: &str = "scene scale and offset";
    const CHECKED: &str = "traced hits finite, exact f64 hit error; volume opacity/depth; encoding";
    let scales = grid.pick(&[1e-3f32, 1.0, 1e3], &[1e-3, 1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3]);
    let offsets = grid.pick(&[0.0f32, 1e4], &[0.0, 1e1, 1e2, 1e3, 1e4]);
    for torus in [false, true] {
        for &scale in &scales {
            for &offset in &offsets {
                let name = if torus { "torus" } else { "sphere" };
                push(rows, AREA, format!("{name}, scale {scale:e}, offset {offset:e}"), CHECKED, || {
                    scale_case(torus, scale, offset)
                });
            }
        }
    }
}
