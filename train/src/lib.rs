//! Neural SDF training (networks, losses, optimisers, datasets, checkpoints).
pub mod data;
pub mod eval;
pub mod checkpoint;
