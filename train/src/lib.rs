//! Neural SDF training (networks, losses, optimisers, datasets, checkpoints).
