//! Accuracy metrics: Chamfer distance between meshes and point clouds (SPEC section 4) over an
//! exact k-d tree, reference points on analytic surfaces for it, the distance of a mesh to an analytic surface
//! without a sampling floor, and PSNR and SSIM of rendered images.
//!
//! ```
//! use nsr_train::eval::chamfer_points;
//! use nsr_sdf::Vec3;
//! let a = [Vec3::zeros(), Vec3::x()];
//! let b = [Vec3::new(0.0, 0.5, 0.0)];
//! let c = chamfer_points(&a, &b).unwrap();
//! // a -> b: (0.5 + sqrt(1.25)) / 2; b -> a: 0.5.
//! assert!((c.forward - (0.5 + 1.25f64.sqrt()) / 2.0).abs() < 1e-6 && (c.backward - 0.5).abs() < 1e-6);
//! ```

mod chamfer;
mod error;
mod kdtree;
mod mesh_distance;
mod psnr;
mod ssim;
mod surface;

pub use chamfer::{Chamfer, ChamferOptions, chamfer_mesh, chamfer_points, mean_nearest_distance};
pub use error::{EvalError, Result};
pub use kdtree::KdTree;
pub use mesh_distance::{MeshDistance, point_triangle};
pub use psnr::{MSE_FLOOR, mean_psnr, psnr};
pub use ssim::{SSIM_WINDOW, ssim};
pub use surface::ReferenceSurface;
