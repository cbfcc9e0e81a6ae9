//! Analytic primitives, each with an exact distance and an analytic gradient where one exists.

mod sphere;
mod torus;

pub use sphere::Sphere;
pub use torus::Torus;
