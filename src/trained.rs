//! What a checkpoint was trained on, from the task description its run saved, so commands that read
//! checkpoints can refuse one of the wrong kind with a message naming the file and what it is.

use anyhow::{Result, bail};
use std::path::Path;

/// What a checkpoint was trained on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trained {
    /// A network fitted to a point cloud (`type: train_points`).
    Points,
    /// Networks trained on posed images (`type: train_images`).
    Images,
}

/// The task of the checkpoint at `path`, from the description its run saved.
pub fn trained(path: &Path) -> Result<Trained> {
    let task = nsr_train::checkpoint::load_checkpoint(path)?.task;
    if task.get("images").is_some() {
        Ok(Trained::Images)
    } else if task.get("points").is_some() {
        Ok(Trained::Points)
    } else {
        bail!("{}: neither a points nor an image-training checkpoint", path.display())
    }
}

/// Refuses a checkpoint that is not an image-training one, for `what` (a command or flag) that needs one.
pub fn require_images(path: &Path, what: &str) -> Result<()> {
    match trained(path)? {
        Trained::Images => Ok(()),
        Trained::Points => bail!(
            "{}: a points checkpoint (a network fitted to a point cloud), but {what} needs an image-training \
             checkpoint (VolSDF, NeuS or NeRF){}",
            path.display(),
            if what == "nsr render" { "" } else { ": use --points" }
        ),
    }
}
