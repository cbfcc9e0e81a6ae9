//! Closed-form first hits of rays, in f64, for the shapes that have one: the references sphere tracing is
//! measured against (the closed-form tests of `nsr-verify`, `nsr front trace`).
//!
//! A sphere's hit is the smaller root of its quadratic; a box's the latest entry over its three slabs; a torus' is
//! its quartic
//! `(|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + y^2)` bracketed on a grid of [`TORUS_STEP`] along the ray (inside the
//! torus' bounding sphere) and bisected to f64 resolution, so two crossings closer than the step (a ray within
//! about the step of the silhouette) can be missed. A scene of spheres, boxes and tori placed by similarity
//! transforms hits where the nearest of its shapes does.
//!
//! ```
//! use nsr_sdf::Vec3;
//! use nsr_sdf::primitives::Sphere;
//! use nsr_sdf::ray::{ExactHits, Vec3d};
//! let hits = ExactHits::sphere(&Sphere::new(Vec3::zeros(), 1.0));
//! let t = hits.first_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::new(0.0, 0.0, -1.0), 5.0).unwrap();
//! assert!((t - 2.0).abs() < 1e-12);
//! ```

use crate::Vec3;
use crate::primitives::{Cuboid, Sphere, Torus};
use crate::scene::{Primitive, Scene, Shape};
use nalgebra::Matrix3;

/// A point or direction in f64.
pub type Vec3d = nalgebra::Vector3<f64>;

/// Grid step of the torus' bracketing search along the ray.
pub const TORUS_STEP: f64 = 1e-3;

/// Distance along the unit ray `(o, d)` to where it enters the sphere of `radius` around `center`, if it does
/// at `t >= 0` (a ray starting inside has none).
pub fn sphere_hit(o: Vec3d, d: Vec3d, center: Vec3d, radius: f64) -> Option<f64> {
    let oc = o - center;
    let b = oc.dot(&d);
    let disc = b * b - (oc.norm_squared() - radius * radius);
    (disc >= 0.0).then(|| -b - disc.sqrt()).filter(|t| *t >= 0.0)
}

/// Distance along the unit ray `(o, d)` to where it enters the box of half extents `half` around `center`, if it
/// does at `t >= 0`: the latest entry into the three slabs, when it comes before the earliest exit (a ray
/// starting inside has none; a direction parallel to a slab keeps the ray in it or misses).
pub fn box_hit(o: Vec3d, d: Vec3d, center: Vec3d, half: Vec3d) -> Option<f64> {
    let (mut enter, mut exit) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        let (lo, hi) = (center[a] - half[a], center[a] + half[a]);
        if d[a] == 0.0 {
            if o[a] < lo || o[a] > hi {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((lo - o[a]) / d[a], (hi - o[a]) / d[a]);
        enter = enter.max(t0.min(t1));
        exit = exit.min(t0.max(t1));
    }
    (enter <= exit && enter >= 0.0).then_some(enter)
}

/// The torus' quartic at `p` (the torus around the z axis through the origin): positive outside.
pub fn torus_quartic(p: Vec3d, major: f64, minor: f64) -> f64 {
    let k = p.norm_squared() + major * major - minor * minor;
    k * k - 4.0 * major * major * (p.x * p.x + p.y * p.y)
}

/// First crossing into the torus of radii `major`, `minor` around the z axis through the origin along the unit
/// ray `(o, d)` in `[0, far]`: a sign change of the quartic on a [`TORUS_STEP`] grid from where the ray enters
/// the bounding sphere, then bisection to f64 resolution.
pub fn torus_hit(o: Vec3d, d: Vec3d, major: f64, minor: f64, far: f64) -> Option<f64> {
    let reach = major + minor;
    let b = o.dot(&d);
    let disc = b * b - (o.norm_squared() - reach * reach);
    if disc < 0.0 {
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

/// A shape with a closed-form hit, in its own frame.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Sphere { center: Vec3d, radius: f64 },
    Box { center: Vec3d, half: Vec3d },
    Torus { center: Vec3d, major: f64, minor: f64 },
}

/// A shape placed by `world = scale * R * local + translation`.
#[derive(Clone, Copy, Debug)]
struct Placed {
    kind: Kind,
    /// `R^T`: world direction to local direction.
    to_local: Matrix3<f64>,
    translation: Vec3d,
    scale: f64,
}

impl Placed {
    fn identity(kind: Kind) -> Self {
        Self { kind, to_local: Matrix3::identity(), translation: Vec3d::zeros(), scale: 1.0 }
    }

    /// The world distance to this shape's first hit: the ray taken into the shape's frame, where distances
    /// are `1 / scale` of the world's.
    fn first_hit(&self, o: Vec3d, d: Vec3d, far: f64) -> Option<f64> {
        let (o, d) = (self.to_local * (o - self.translation) / self.scale, self.to_local * d);
        let t = match self.kind {
            Kind::Sphere { center, radius } => sphere_hit(o, d, center, radius),
            Kind::Box { center, half } => box_hit(o, d, center, half),
            Kind::Torus { center, major, minor } => torus_hit(o - center, d, major, minor, far / self.scale),
        };
        t.map(|t| t * self.scale).filter(|t| *t <= far)
    }
}

fn f64s(v: Vec3) -> Vec3d {
    v.cast::<f64>()
}

/// The closed-form first hits of a sphere, a box, a torus or a scene of them.
#[derive(Clone, Debug)]
pub struct ExactHits {
    shapes: Vec<Placed>,
}

impl ExactHits {
    /// The hits of `sphere`.
    pub fn sphere(sphere: &Sphere) -> Self {
        let kind = Kind::Sphere { center: f64s(sphere.center), radius: sphere.radius as f64 };
        Self { shapes: vec![Placed::identity(kind)] }
    }

    /// The hits of `cuboid` (axis-aligned in its frame).
    pub fn cuboid(cuboid: &Cuboid) -> Self {
        let kind = Kind::Box { center: f64s(cuboid.center), half: f64s(cuboid.half_extents) };
        Self { shapes: vec![Placed::identity(kind)] }
    }

    /// The hits of `torus` (around the z axis).
    pub fn torus(torus: &Torus) -> Self {
        let kind = Kind::Torus { center: f64s(torus.center), major: torus.major as f64, minor: torus.minor as f64 };
        Self { shapes: vec![Placed::identity(kind)] }
    }

    /// The hits of `scene`, or `None` when one of its shapes is not a sphere, a box or a torus.
    pub fn scene(scene: &Scene) -> Option<Self> {
        scene.shapes().iter().map(Self::shape).collect::<Option<Vec<_>>>().map(|shapes| Self { shapes })
    }

    fn shape(shape: &Shape) -> Option<Placed> {
        let kind = match shape.primitive() {
            Primitive::Sphere(s) => Self::sphere(s).shapes[0].kind,
            Primitive::Cuboid(b) => Self::cuboid(b).shapes[0].kind,
            Primitive::Torus(t) => Self::torus(t).shapes[0].kind,
            _ => return None,
        };
        let rotation = shape.rotation().to_rotation_matrix().into_inner().cast::<f64>();
        Some(Placed {
            kind,
            to_local: rotation.transpose(),
            translation: f64s(shape.translation()),
            scale: shape.scale() as f64,
        })
    }

    /// Distance along the unit ray `(o, d)` to its first hit within `far`, if any.
    pub fn first_hit(&self, o: Vec3d, d: Vec3d, far: f64) -> Option<f64> {
        self.shapes.iter().filter_map(|s| s.first_hit(o, d, far)).min_by(f64::total_cmp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Sdf;
    use nalgebra::UnitQuaternion;

    /// A hit lies on the surface: the exact field there is zero to f32 rounding of |p| ~ 3 (1e-6).
    fn on_surface(sdf: &dyn Sdf, o: Vec3d, d: Vec3d, t: f64) {
        let p = o + d * t;
        let v = sdf.distance(Vec3::new(p.x as f32, p.y as f32, p.z as f32));
        assert!(v.abs() < 2e-6, "distance {v} at the hit {t}");
    }

    #[test]
    fn hits_of_a_placed_scene_lie_on_its_surface_and_are_the_nearest() {
        let turn = UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1);
        let scene = Scene::new(vec![
            (Shape::new(Torus::new(Vec3::zeros(), 1.0, 0.25)).scaled(0.8).rotated(turn), [1.0; 3]),
            (Shape::new(Sphere::new(Vec3::new(0.5, 0.0, 0.0), 0.5)).scaled(0.5).translated(Vec3::z()), [1.0; 3]),
            (
                Shape::new(Cuboid::new(Vec3::zeros(), Vec3::new(0.3, 0.2, 0.4)))
                    .rotated(turn.inverse())
                    .scaled(1.2)
                    .translated(Vec3::new(-0.6, 0.0, -0.5)),
                [1.0; 3],
            ),
        ])
        .unwrap();
        let hits = ExactHits::scene(&scene).unwrap();
        let o = Vec3d::new(0.2, -3.0, 0.4);
        let mut found = 0;
        for k in 0..200 {
            let a = k as f64 / 200.0 * 0.6 - 0.3;
            let d = Vec3d::new(a, 1.0, 0.6 * a).normalize();
            let Some(t) = hits.first_hit(o, d, 10.0) else { continue };
            found += 1;
            on_surface(&scene, o, d, t);
            // Nothing nearer: the field stays positive on a fine grid before the hit.
            assert!((1..100).all(|j| scene.distance((o + d * (t * j as f64 / 100.0)).cast()) > 0.0));
        }
        assert!(found > 50, "{found} rays hit");
    }

    #[test]
    fn a_scene_with_another_primitive_has_no_closed_form() {
        let o = crate::primitives::Octahedron::new(Vec3::zeros(), 0.5);
        assert!(ExactHits::scene(&Scene::new(vec![(Shape::new(o), [1.0; 3])]).unwrap()).is_none());
    }

    #[test]
    fn rays_starting_inside_or_beyond_far_have_no_hit() {
        let hits = ExactHits::sphere(&Sphere::new(Vec3::zeros(), 1.0));
        assert_eq!(hits.first_hit(Vec3d::zeros(), Vec3d::x(), 5.0), None);
        assert_eq!(hits.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 1.5), None);
        let torus = ExactHits::torus(&Torus::new(Vec3::zeros(), 1.0, 0.25));
        let t = torus.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 5.0).unwrap();
        assert!((t - 1.75).abs() < 1e-12, "{t}");
        assert_eq!(torus.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 1.7), None);
    }

    #[test]
    fn box_hits_enter_the_nearest_face_and_parallel_rays_stay_in_their_slab() {
        let hits = ExactHits::cuboid(&Cuboid::new(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.5, 1.0, 0.25)));
        // Along the axes: the face at x = -0.5 from x = -3; the face at z = 1.25 from above; a ray parallel to the
        // x slab but outside the y one misses; a ray starting inside has no hit.
        let t = hits.first_hit(Vec3d::new(-3.0, 0.2, 1.1), Vec3d::x(), 10.0).unwrap();
        assert!((t - 2.5).abs() < 1e-12, "{t}");
        let t = hits.first_hit(Vec3d::new(0.1, -0.3, 4.0), -Vec3d::z(), 10.0).unwrap();
        assert!((t - 2.75).abs() < 1e-12, "{t}");
        assert_eq!(hits.first_hit(Vec3d::new(-3.0, 1.5, 1.0), Vec3d::x(), 10.0), None);
        assert_eq!(hits.first_hit(Vec3d::new(0.0, 0.0, 1.0), Vec3d::y(), 10.0), None);
        // Diagonal rays that hit land on the surface of the exact box field.
        let b = Cuboid::new(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.5, 1.0, 0.25));
        let o = Vec3d::new(2.0, -2.5, 2.0);
        for k in 0..100 {
            // Aimed at points inside the box, so every ray hits.
            let target = Vec3d::new(0.01 * k as f64 - 0.5, 0.02 * k as f64 - 1.0, 1.0);
            let d = (target - o).normalize();
            let t = hits.first_hit(o, d, 10.0).unwrap_or_else(|| panic!("ray {k} misses"));
            on_surface(&b, o, d, t);
        }
    }
}
