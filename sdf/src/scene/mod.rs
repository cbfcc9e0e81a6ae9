//! Scenes of many coloured, transformed primitives behind a BVH (with a grid of candidate lists
//! built from it for the region the shapes fill), and the builders that make the benchmark and
//! config scenes.

mod builders;
mod bvh;
mod grid;
mod primitive;
#[allow(clippy::module_inception)] // `scene::scene` holds the `Scene` type itself
mod scene;
mod shape;

pub use builders::MAX_PRIMITIVES;
pub(crate) use bvh::Bvh;
pub use primitive::Primitive;
pub use scene::{BruteForce, Rgb, Scene};
pub use shape::Shape;
