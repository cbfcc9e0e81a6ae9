//! Posed images for training VolSDF, NeuS and NeRF: a NeRF-synthetic dataset folder loaded at the training size,
//! and seeded batches of rays with the colours they should render to.
//!
//! A dataset is `<dir>/transforms_<split>.json` (`camera_angle_x` and per frame a `file_path` and a 4x4 OpenGL
//! camera-to-world `transform_matrix`, SPEC section 2) plus one RGBA or RGB image per frame, all of one size.
//! [`PosedDataset::load`] resamples every view to [`PosedOptions::image_size`] on premultiplied alpha (so the
//! colour hidden under transparent pixels cannot fringe the silhouette), composites it onto the background, and
//! gives each view the camera [`nsr_render::Camera::from_nerf`] makes at the target size, so the field of view
//! stays that of the file. Views can be held out for evaluation (every K-th) and the training set cut to N views
//! drawn with a seed, as the fewer-views studies do. [`PosedDataset::sample`] draws the rays of a step;
//! [`PosedView::rays`] gives a whole view in pixel order for evaluation renders; [`load_cameras`] reads the poses
//! alone, for rendering them.
//!
//! Every problem is a [`crate::data::DataError`] naming the JSON or image file in one line, and is found before
//! any image is decoded where it can be; an image header claiming more than [`MAX_VIEW_PIXELS`] is refused
//! unread.
//!
//! ```
//! use nsr_train::data::posed::{PosedDataset, PosedOptions};
//! use rand::SeedableRng;
//! let dir = std::env::temp_dir().join(format!("nsr-posed-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! // One 4x4 view of half-transparent red, seen from z = 4 looking along -z.
//! image::RgbaImage::from_pixel(4, 4, image::Rgba([255, 0, 0, 128])).save(dir.join("r_0.png")).unwrap();
//! let pose = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 4], [0, 0, 0, 1]]";
//! let json = format!(r#"{{"camera_angle_x": 0.7, "frames": [{{"file_path": "./r_0", "transform_matrix": {pose}}}]}}"#);
//! std::fs::write(dir.join("transforms_train.json"), json).unwrap();
//!
//! let data = PosedDataset::load(&dir, &PosedOptions { image_size: [2, 2], ..Default::default() }).unwrap();
//! let batch = data.sample(&mut rand_pcg::Pcg64::seed_from_u64(0), 3);
//! assert_eq!(batch.directions.dim(), (3, 3));
//! assert_eq!(batch.origins.row(0).to_vec(), [0.0, 0.0, 4.0]);
//! assert!((batch.colors[(0, 0)] - 128.0 / 255.0).abs() < 1e-5); // red at half coverage, on black
//!
//! let err = PosedDataset::load(&dir, &PosedOptions { num_views: Some(2), ..Default::default() }).unwrap_err();
//! assert!(err.to_string().ends_with(
//!     "transforms_train.json: option `num_views`: expected 1..=1 (the training views: 1 in the file), got 2"
//! ));
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

mod batch;
mod dataset;
mod images;
mod options;
mod selection;
mod transforms;

pub use batch::RayBatch;
pub use dataset::{PosedDataset, PosedView};
pub use options::{MAX_VIEW_PIXELS, PosedOptions};
pub use selection::ViewSelection;
pub use transforms::load_cameras;
