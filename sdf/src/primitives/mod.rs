//! Analytic primitives, each with an exact distance (the ellipsoid: a 1-Lipschitz bound) and an
//! analytic gradient, tight bounds, and a vectorised batch path. Axis-symmetric shapes use the z
//! axis, as the torus does; place them elsewhere with [`crate::ops`] or a [`crate::scene::Shape`].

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
