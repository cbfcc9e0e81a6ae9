//! Neural SDF training (networks, losses, optimisers, datasets, checkpoints).
pub mod data;
