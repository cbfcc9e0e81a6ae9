//! Cameras, rays, sphere tracing over any distance field, shading, images and GIFs.
#![warn(missing_docs)]

pub mod mesh;
