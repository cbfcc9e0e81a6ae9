//! Cameras, rays, sphere tracing over any distance field, shading, images and GIFs.
//!
//! The central types are [`Camera`] (pinhole cameras in the SPEC conventions: look-at, turntable and
//! NeRF-synthetic poses), [`TraceSettings`] and [`TraceImage`] (what [`trace`] returns for every pixel), and
//! [`Shading`] (how a traced frame becomes colours). The tracer sees a scene only through
//! [`nsr_sdf::Sdf`], so analytic scenes and trained networks render through the same code. [`volume`] renders
//! radiance fields (VolSDF, NeuS, NeRF densities) by sampling and compositing along rays, for training and images.
//!
//! ```
//! use nsr_render::{Camera, TraceSettings, trace};
//! use nsr_sdf::{Vec3, primitives::Sphere};
//! let camera = Camera::look_at(Vec3::new(0.0, -3.0, 0.0), Vec3::zeros(), Vec3::z(), 1.0, 24, 12).unwrap();
//! let frame = trace(&Sphere::new(Vec3::zeros(), 1.0), &camera, &TraceSettings::default());
//! let art: String = (0..12)
//!     .map(|j| (0..24).map(|i| if frame.is_hit(i, j) { '#' } else { '.' }).collect::<String>() + "\n")
//!     .collect();
//! assert!(frame.is_hit(12, 6) && !frame.is_hit(0, 0));
//! print!("{art}");
//! ```
//!
//! The same sphere volume-rendered with VolSDF's density (`alpha = 1 / beta`: opaque inside), its opacity at 8x8:
//!
//! ```
//! use nsr_render::Camera;
//! use nsr_render::volume::{DensityKind, SdfField, VolumeSettings, render_image};
//! use nsr_sdf::{Vec3, primitives::Sphere};
//! let camera = Camera::look_at(Vec3::new(0.0, -4.0, 0.0), Vec3::zeros(), Vec3::z(), 2.0, 8, 8).unwrap();
//! let density = DensityKind::VolSdf { alpha: 100.0, beta: 0.01 };
//! let margin = density.margin(1e-6, 4.0).unwrap(); // rays farther than this from the surface are skipped
//! let field = SdfField::new(Sphere::new(Vec3::zeros(), 1.0), [1.0; 3], margin);
//! let image = render_image(&field, &camera, &VolumeSettings { density, ..VolumeSettings::default() });
//! let opacity = &image.pixels.opacity;
//! assert!(opacity[3 * 8 + 3] > 0.999 && opacity[0] < 1e-6);
//! ```
#![warn(missing_docs)]

pub mod accel;
pub mod camera;
pub mod config;
mod error;
pub mod mesh;
pub mod output;
pub mod shade;
pub mod splat;
pub mod tracer;
pub mod turntable;
pub mod volume;
mod zero;

pub use camera::{Camera, Ray};
pub use error::{Error, Result};
pub use shade::{Shading, rainbow, shade};
pub use tracer::{TraceImage, TraceSettings, trace, trace_into};
