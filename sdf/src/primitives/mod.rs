//! Analytic primitives, each with an exact distance (the ellipsoid: a 1-Lipschitz bound) and an
//! analytic gradient, tight bounds, and a vectorised batch path. Axis-symmetric shapes use the z
//! axis, as the torus does; place them elsewhere with [`crate::ops`] or a [`crate::scene::Shape`].
//!
//! | primitive | field | Lipschitz |
//! |---|---|---|
//! | [`Sphere`], [`Cuboid`], [`RoundedBox`], [`CappedCylinder`], [`Capsule`], [`CappedCone`], [`Octahedron`] | exact | 1 |
//! | [`Torus`] | exact (spindle torus, minor > major: exact outside, bound inside) | 1 |
//! | [`Plane`] | exact; bounds infinite (one side finite when axis-aligned) | 1 |
//! | [`Ellipsoid`] | bound, `|f| <=` true distance, off by up to `r_max / r_min` | 1 |
//!
//! Every constructor has a `try_new` that returns [`crate::Error`] for degenerate parameters;
//! `new` panics with the same message.

mod capsule;
mod cone;
mod cuboid;
mod cylinder;
mod ellipsoid;
mod octahedron;
mod plane;
mod rounded_box;
mod sphere;
mod torus;

pub use capsule::Capsule;
pub use cone::CappedCone;
pub use cuboid::Cuboid;
pub use cylinder::CappedCylinder;
pub use ellipsoid::Ellipsoid;
pub use octahedron::Octahedron;
pub use plane::Plane;
pub use rounded_box::RoundedBox;
pub use sphere::Sphere;
pub use torus::Torus;
