//! Closed-form first hits of rays, in f64, for every primitive and scenes of them: the references sphere tracing
//! is measured against (the closed-form tests of `nsr-verify`, `nsr front trace`).
//!
//! Every primitive but the torus is convex, so a line meets it in one span whose ends are found exactly: the
//! roots of a quadric (sphere, ellipsoid, the tube of a cylinder or capsule, a cone's nappe) and the planes of
//! slabs (box, octahedron, caps, a plane's half-space), overlapped for an intersection and joined for a union of
//! parts (a capsule, a rounded box). The torus' quartic is bracketed and bisected (see [`torus_hit`]). A scene's
//! shapes are placed by similarity transforms, and a ray hits where the nearest of them does.
//!
//! A ray that starts inside a solid (a scene's: inside any of its shapes) has no hit: the references are for
//! cameras outside the surface.
//!
//! ```
//! use nsr_sdf::Vec3;
//! use nsr_sdf::primitives::{Capsule, Sphere};
//! use nsr_sdf::ray::{ExactHits, Vec3d};
//! let hits = ExactHits::primitive(&Sphere::new(Vec3::zeros(), 1.0).into());
//! let t = hits.first_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::new(0.0, 0.0, -1.0), 5.0).unwrap();
//! assert!((t - 2.0).abs() < 1e-12);
//! // A capsule along z from -1 to 1 of radius 0.5, met from the side and along its axis.
//! let capsule = ExactHits::primitive(&Capsule::new(-Vec3::z(), Vec3::z(), 0.5).into());
//! let t = capsule.first_hit(Vec3d::new(3.0, 0.0, 0.2), Vec3d::new(-1.0, 0.0, 0.0), 5.0).unwrap();
//! assert!((t - 2.5).abs() < 1e-12);
//! let t = capsule.first_hit(Vec3d::new(0.0, 0.0, 3.0), Vec3d::new(0.0, 0.0, -1.0), 5.0).unwrap();
//! assert!((t - 1.5).abs() < 1e-12);
//! ```

mod solids;
mod span;
mod torus;

pub use torus::{TORUS_STEP, torus_hit, torus_inside, torus_quartic};

use crate::Vec3;
use crate::scene::{Primitive, Scene, Shape};
use nalgebra::Matrix3;
use span::Span;

/// A point or direction in f64.
pub type Vec3d = nalgebra::Vector3<f64>;

/// Distance along the unit ray `(o, d)` to where it enters the sphere of `radius` around `center`, if it does
/// at `t >= 0` (a ray starting inside has none).
pub fn sphere_hit(o: Vec3d, d: Vec3d, center: Vec3d, radius: f64) -> Option<f64> {
    Entry::of(Span::ball(o, d, center, radius), f64::INFINITY).hit()
}

/// Distance along the unit ray `(o, d)` to where it enters the box of half extents `half` around `center`, if it
/// does at `t >= 0`: the latest entry into the three slabs, when it comes before the earliest exit (a ray
/// starting inside has none; a direction parallel to a slab keeps the ray in it or misses).
pub fn box_hit(o: Vec3d, d: Vec3d, center: Vec3d, half: Vec3d) -> Option<f64> {
    Entry::of(solids::axis_box(o, d, center, half), f64::INFINITY).hit()
}

/// Where a ray meets one solid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Entry {
    /// It starts inside.
    Inside,
    /// It enters at this distance.
    At(f64),
    /// Not within `far`.
    Miss,
}

impl Entry {
    /// The entry of a ray from `t = 0` into a solid spanning `span` of its line.
    fn of(span: Span, far: f64) -> Entry {
        if span.is_empty() || span.exit < 0.0 || span.enter > far {
            Entry::Miss
        } else if span.enter < 0.0 {
            Entry::Inside
        } else {
            Entry::At(span.enter)
        }
    }

    fn hit(self) -> Option<f64> {
        match self {
            Entry::At(t) => Some(t),
            Entry::Inside | Entry::Miss => None,
        }
    }
}

/// A primitive placed by `world = scale * R * local + translation`.
#[derive(Clone, Copy, Debug)]
struct Placed {
    primitive: Primitive,
    /// `R^T`: world direction to local direction.
    to_local: Matrix3<f64>,
    translation: Vec3d,
    scale: f64,
    /// A ball around the primitive in its frame (centre, radius), infinite for a plane: a line that passes it
    /// by cannot meet the primitive, which spares the exact test for most of a large scene.
    reach: (Vec3d, f64),
}

impl Placed {
    fn new(primitive: Primitive, to_local: Matrix3<f64>, translation: Vec3d, scale: f64) -> Self {
        let bounds = crate::Sdf::bounds(&primitive);
        let (lo, hi) = (f64s(bounds.min), f64s(bounds.max));
        let reach = match bounds.is_finite() {
            true => (0.5 * (lo + hi), 0.5 * (hi - lo).norm() * (1.0 + 1e-9)),
            false => (Vec3d::zeros(), f64::INFINITY),
        };
        Self { primitive, to_local, translation, scale, reach }
    }

    /// Where the world ray enters this shape: the ray taken into the shape's frame, where distances are
    /// `1 / scale` of the world's.
    fn entry(&self, o: Vec3d, d: Vec3d, far: f64) -> Entry {
        let (o, d) = (self.to_local * (o - self.translation) / self.scale, self.to_local * d);
        // The line's distance from the ball's centre, |w x d| for the unit d (no cancellation for far origins).
        if (o - self.reach.0).cross(&d).norm_squared() > self.reach.1 * self.reach.1 {
            return Entry::Miss;
        }
        let far = far / self.scale;
        let convex = |span| Entry::of(span, far);
        let entry = match &self.primitive {
            Primitive::Torus(t) => torus::entry(t, o, d, far),
            Primitive::Sphere(s) => convex(solids::sphere(s, o, d)),
            Primitive::Ellipsoid(e) => convex(solids::ellipsoid(e, o, d)),
            Primitive::Cuboid(b) => convex(solids::cuboid(b, o, d)),
            Primitive::RoundedBox(r) => convex(solids::rounded_box(r, o, d)),
            Primitive::Octahedron(oct) => convex(solids::octahedron(oct, o, d)),
            Primitive::CappedCylinder(c) => convex(solids::cylinder(c, o, d)),
            Primitive::CappedCone(c) => convex(solids::cone(c, o, d)),
            Primitive::Capsule(c) => convex(solids::capsule(c, o, d)),
            Primitive::Plane(p) => convex(solids::plane(p, o, d)),
        };
        match entry {
            Entry::At(t) => Entry::At(t * self.scale),
            other => other,
        }
    }
}

/// A single-precision vector in f64.
pub(crate) fn f64s(v: Vec3) -> Vec3d {
    v.cast::<f64>()
}

/// The closed-form first hits of a primitive or a scene of them.
#[derive(Clone, Debug)]
pub struct ExactHits {
    shapes: Vec<Placed>,
}

impl ExactHits {
    /// The hits of `primitive`.
    pub fn primitive(primitive: &Primitive) -> Self {
        Self { shapes: vec![Placed::new(*primitive, Matrix3::identity(), Vec3d::zeros(), 1.0)] }
    }

    /// The hits of `scene`.
    pub fn scene(scene: &Scene) -> Self {
        Self { shapes: scene.shapes().iter().map(Self::shape).collect() }
    }

    fn shape(shape: &Shape) -> Placed {
        let rotation = shape.rotation().to_rotation_matrix().into_inner().cast::<f64>();
        Placed::new(*shape.primitive(), rotation.transpose(), f64s(shape.translation()), shape.scale() as f64)
    }

    /// Distance along the unit ray `(o, d)` to its first hit within `far`, if any; none for a ray starting inside
    /// a shape.
    pub fn first_hit(&self, o: Vec3d, d: Vec3d, far: f64) -> Option<f64> {
        let mut first: Option<f64> = None;
        for shape in &self.shapes {
            match shape.entry(o, d, far) {
                Entry::Inside => return None,
                Entry::At(t) => first = Some(first.map_or(t, |f| f.min(t))),
                Entry::Miss => {}
            }
        }
        first
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Sdf;
    use crate::primitives::{Cuboid, Sphere, Torus};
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
        let hits = ExactHits::scene(&scene);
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
    fn rays_starting_inside_or_beyond_far_have_no_hit() {
        let hits = ExactHits::primitive(&Sphere::new(Vec3::zeros(), 1.0).into());
        assert_eq!(hits.first_hit(Vec3d::zeros(), Vec3d::x(), 5.0), None);
        assert_eq!(hits.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 1.5), None);
        let torus = ExactHits::primitive(&Torus::new(Vec3::zeros(), 1.0, 0.25).into());
        let t = torus.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 5.0).unwrap();
        assert!((t - 1.75).abs() < 1e-12, "{t}");
        assert_eq!(torus.first_hit(Vec3d::new(-3.0, 0.0, 0.0), Vec3d::x(), 1.7), None);
    }

    #[test]
    fn box_hits_enter_the_nearest_face_and_parallel_rays_stay_in_their_slab() {
        let hits = ExactHits::primitive(&Cuboid::new(Vec3::new(0.0, 0.0, 1.0), Vec3::new(0.5, 1.0, 0.25)).into());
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
