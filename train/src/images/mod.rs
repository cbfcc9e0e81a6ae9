//! Training networks on posed images by volume rendering (the course's part 3, VolSDF, and its NeuS and NeRF
//! variants): config, the networks as radiance fields, the step and its losses, the task the training driver runs,
//! and the previews.

mod config;
mod density;
mod field;
mod previews;
mod saved;
mod selection;
mod step;
mod task;
pub mod views;

pub use config::{HashGridSection, ImagesConfig, ImagesData, RadianceSection};
pub use density::{BETA_PARAM, TrainedDensity};
pub use field::{EmptySpace, FrozenField, TapeField, empty_margin};
pub use previews::{render_colour, render_geometry};
pub use saved::{SavedImages, load_networks};
pub use selection::{COARSE_GROUP, Selection, coarse_tau, weights};
pub use step::{GeometryWeights, ImageBatch, ImageLosses, fused_geometry_applies, loss_var, pretrain_step, tape_step};
pub use task::{ImagesEvaluation, ImagesOutcome, ImagesTask, Summary, train_images};
