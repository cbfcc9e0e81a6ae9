//! Signed distance fields: analytic primitives, operations that combine them, and scenes of many
//! primitives behind a bounding-volume hierarchy.
//!
//! The central types are [`Sdf`] (any distance field, queried one point or a batch at a time,
//! with bounds and a Lipschitz bound), [`Aabb`] (where a field's surface can be), [`Points`]
//! (a structure-of-arrays batch of query points) and [`scene::Scene`] (many coloured shapes,
//! queried through a BVH). Renderers see only [`Sdf`], so a trained network plugs in beside the
//! analytic shapes.
//!
//! ```
//! use nsr_sdf::ops::SdfExt;
//! use nsr_sdf::primitives::{Cuboid, Sphere, Torus};
//! use nsr_sdf::scene::{Scene, Shape};
//! use nsr_sdf::{Sdf, Vec3};
//!
//! // A unit sphere with a box cut out of its top, moved up by 1.
//! let body = Sphere::new(Vec3::zeros(), 1.0)
//!     .subtract(Cuboid::new(Vec3::new(0.0, 0.0, 1.0), Vec3::repeat(0.5)))
//!     .translate(Vec3::z());
//! assert!((body.distance(Vec3::new(2.0, 0.0, 1.0)) - 1.0).abs() < 1e-6);
//! assert!(body.bounds().min.z >= 0.0);
//!
//! // A scene: distance and which shape is nearest, through the BVH.
//! let scene = Scene::new(vec![
//!     (Shape::new(Torus::new(Vec3::zeros(), 1.0, 0.25)), [1.0, 0.5, 0.0]),
//!     (Shape::new(Sphere::new(Vec3::new(3.0, 0.0, 0.0), 0.5)), [0.0, 0.5, 1.0]),
//! ])
//! .unwrap();
//! let (d, i) = scene.nearest(Vec3::new(3.0, 0.0, 1.0));
//! assert_eq!(i, 1);
//! assert!((d - 0.5).abs() < 1e-6);
//! assert_eq!(scene.distance(Vec3::new(3.0, 0.0, 1.0)), scene.distance_brute(Vec3::new(3.0, 0.0, 1.0)));
//!
//! // Bad parameters are errors a caller can report.
//! let e = Sphere::try_new(Vec3::zeros(), -1.0).unwrap_err();
//! assert_eq!(e.to_string(), "radius must be > 0 and finite, got -1");
//! ```
#![warn(missing_docs)]

mod aabb;
mod error;
mod field;
mod kernel;
pub mod ops;
mod points;
pub mod primitives;
pub mod ray;
pub mod scene;

pub use aabb::Aabb;
pub use error::{Error, Result};
pub use field::Sdf;
pub use points::Points;

/// A point or direction in 3D, single precision (the renderers' working type).
pub type Vec3 = nalgebra::Vector3<f32>;

/// A 3x3 single-precision matrix (rotations).
pub type Mat3 = nalgebra::Matrix3<f32>;
