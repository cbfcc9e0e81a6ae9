//! A torus' first hit: its quartic `(|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2)` bracketed on a grid of
//! [`TORUS_STEP`] along the ray (inside the torus' bounding sphere) and bisected to f64 resolution, so two
//! crossings closer than the step (a ray within about the step of the silhouette) can be missed.

use super::{Entry, Vec3d, f64s};
use crate::primitives::Torus;

/// Grid step of the torus' bracketing search along the ray.
pub const TORUS_STEP: f64 = 1e-3;

/// The torus' quartic at `p` (the torus around the z axis through the origin): positive outside.
pub fn torus_quartic(p: Vec3d, major: f64, minor: f64) -> f64 {
    let k = p.norm_squared() + major * major - minor * minor;
    k * k - 4.0 * major * major * (p.x * p.x + p.y * p.y)
}

/// Whether `p` is in the solid torus around the z axis through the origin: within `minor` of the circle of radius
/// `major`. (The quartic's sign is not this test when `minor > major`: it is positive again in the lens the tube
/// sweeps through twice, around the axis.)
pub fn torus_inside(p: Vec3d, major: f64, minor: f64) -> bool {
    let ring = (p.x * p.x + p.y * p.y).sqrt() - major;
    ring * ring + p.z * p.z <= minor * minor
}

/// Where the ray `(o, d)` (in the torus' frame) meets `torus` within `far`.
pub(super) fn entry(torus: &Torus, o: Vec3d, d: Vec3d, far: f64) -> Entry {
    let (o, major, minor) = (o - f64s(torus.center), torus.major as f64, torus.minor as f64);
    if torus_inside(o, major, minor) {
        return Entry::Inside;
    }
    torus_hit(o, d, major, minor, far).map_or(Entry::Miss, Entry::At)
}

/// First crossing into the torus of radii `major`, `minor` around the z axis through the origin along the unit
/// ray `(o, d)` in `[0, far]`: a sign change of the quartic on a [`TORUS_STEP`] grid from where the ray enters
/// the bounding sphere, then bisection to f64 resolution. A ray starting inside has none.
pub fn torus_hit(o: Vec3d, d: Vec3d, major: f64, minor: f64, far: f64) -> Option<f64> {
    let reach = major + minor;
    let b = o.dot(&d);
    let disc = b * b - (o.norm_squared() - reach * reach);
    if disc < 0.0 || torus_inside(o, major, minor) {
        return None;
    }
    // A step either side of the bounding sphere, which touches the torus along its outer equator.
    let (enter, exit) = ((-b - disc.sqrt() - TORUS_STEP).max(0.0), (-b + disc.sqrt() + TORUS_STEP).min(far));
    let f = |t: f64| torus_quartic(o + d * t, major, minor);
    let mut t0 = enter;
    let mut f0 = f(t0);
    while t0 < exit {
        let t1 = t0 + TORUS_STEP;
        let f1 = f(t1);
        if f0 > 0.0 && f1 <= 0.0 {
            let (mut a, mut b) = (t0, t1);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if f(m) > 0.0 { a = m } else { b = m }
            }
            return Some(a).filter(|t| *t <= far);
        }
        (t0, f0) = (t1, f1);
    }
    None
}
