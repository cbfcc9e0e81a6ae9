//! Point clouds for fitting neural SDFs: reading `.npz`/`.npy`, `.ply` and `.xyz` files,
//! validation, centring and the assignment's even/odd split; and, in [`posed`], posed images for
//! training on views.
//!
//! [`load_point_cloud`] reads and checks a file into a [`PointCloud`]; every failure is a
//! [`DataError`] that prints as one line naming the file and the problem.
//!
//! ```
//! use nsr_train::data::{PointCloud, load_point_cloud, LoadOptions};
//! use nsr_sdf::Vec3;
//! let dir = std::env::temp_dir().join(format!("nsr-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("two.xyz");
//! std::fs::write(&path, "0 0 0\n2 4 6\n").unwrap();
//! let mut cloud = load_point_cloud(&path, &LoadOptions::default()).unwrap();
//! assert_eq!(cloud.centre(), Vec3::new(1.0, 2.0, 3.0));
//! std::fs::write(&path, "0 0 nan\n").unwrap();
//! let err = load_point_cloud(&path, &LoadOptions::default()).unwrap_err();
//! assert!(err.to_string().ends_with("two.xyz: point 0 is not finite: (0, 0, NaN)"));
//! ```

mod cloud;
mod error;
mod load;
pub mod npy;
mod npz;
mod ply;
pub mod posed;
mod xyz;

pub use cloud::PointCloud;
pub use error::{DataError, DataErrorKind, Result, escape_controls};
pub use load::{LoadOptions, load_point_cloud};
