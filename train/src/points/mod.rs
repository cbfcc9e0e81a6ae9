//! Fitting a neural SDF to a point cloud (the course's part 2): config, losses, batches, the training step (fused
//! and on the tape), the task the training driver runs, and the previews.

mod config;
mod losses;
mod previews;
mod sampler;
mod saved;
mod step;
mod task;

pub use config::{DataConfig, ImplicitConfig, PointsConfig};
pub use losses::{INTER_SHARPNESS, LossWeights, Losses, losses_var};
pub use sampler::{epoch_batches, gather, uniform_points};
pub use saved::{SavedRun, load_field};
pub use step::{Batch, fit_on_tape, fused_applies, fused_step, loss_var, pretrain_step, tape_step};
pub use task::{
    Clouds, PointsEvaluation, PointsOutcome, PointsTask, SURFACE_PAD, Summary, extract_mesh, load_clouds,
    surface_bounds, train_points,
};
