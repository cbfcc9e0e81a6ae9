//! Reference comparisons: the sphere tracer against closed-form answers, trimesh + embree and Mitsuba 3 on
//! finely tessellated copies of the analytic scenes, with per-pixel tolerances derived from the tessellation
//! bound; plus the autodiff gradient checks (in `tests/`).
//!
//! The fixtures (`verify/fixtures/<view>/*.npy` and `note.json`) are made by `verify/refs/regenerate.sh` from
//! pinned Python tools and committed, so the tests need no Python. The central types are [`ViewFixture`] (one
//! view's reference arrays and the bounds they come with), [`Bounds`] (the per-pixel tolerances),
//! [`compare::check_view`] (every comparison of one view) and [`Row`] (one line of the report table that the
//! `verify` binary prints).
//!
//! ```no_run
//! use nsr_verify::{compare, fixture, spec::{Build, ScenesFile}};
//! let scenes = ScenesFile::load(&fixture::scenes_json()).unwrap();
//! let view = fixture::ViewFixture::load(&fixture::default_dir().join("torus_close")).unwrap();
//! for row in compare::check_view(&view, &scenes, Build::Ops).unwrap() {
//!     assert!(row.pass, "{row:?}");
//! }
//! ```
#![warn(missing_docs)]

pub mod compare;
pub mod conformance;
pub mod fixture;
mod report;
pub mod spec;
pub mod stress;
mod tolerance;

pub use fixture::ViewFixture;
pub use report::{Row, table};
pub use tolerance::Bounds;
