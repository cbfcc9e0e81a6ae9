//! Fitting a neural SDF to a point cloud (the course's part 2): config, losses, batches, the training step (fused
//! and on the tape), the training loop with checkpoints and resume, and the turntable renders.

mod config;
mod losses;
mod sampler;
mod saved;
mod step;
mod trainer;
mod turntable;

pub use config::{DataConfig, ImplicitConfig, PointsConfig, RendererConfig, TrainingConfig};
pub use losses::{INTER_SHARPNESS, LossWeights, Losses, losses_var};
pub use sampler::{epoch_batches, gather, uniform_points};
pub use saved::{SavedRun, load_field, to_tensors};
pub use step::{Batch, fused_applies, fused_step, pretrain_step, tape_step};
pub use trainer::{
    Clouds, SURFACE_PAD, Summary, TimelinePoint, extract_mesh, load_clouds, surface_bounds, train_points,
};
pub use turntable::{cameras, render_cloud, render_surface};
