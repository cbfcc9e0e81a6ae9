//! What a `points` checkpoint holds beyond the weights, and how a network comes back from one.

use crate::checkpoint::{Checkpoint, load_checkpoint, load_params};
use crate::model::{Init, NetworkConfig, NeuralSdf, SdfNetwork};
use crate::{Error, Result};
use nsr_sdf::{Aabb, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint's task description: the run's config and the geometry a reader needs to use the network.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedRun {
    /// The `points` config as the run used it.
    pub points: serde_json::Value,
    /// The network's shape.
    pub network: NetworkConfig,
    /// The offset subtracted from the cloud (its mean) to centre it: add it back to return to file coordinates.
    pub centre: [f32; 3],
    /// The box holding the surface of interest (the cloud's padded bounds, centred coordinates).
    pub surface_bounds: [[f32; 3]; 2],
}

impl SavedRun {
    /// The surface box.
    pub fn bounds(&self) -> Aabb {
        Aabb::new(Vec3::from(self.surface_bounds[0]), Vec3::from(self.surface_bounds[1]))
    }

    /// Reads a checkpoint's task description (`saved`, from the checkpoint at `path`).
    pub fn from_json(saved: &serde_json::Value, path: &Path) -> Result<SavedRun> {
        serde_json::from_value(saved.clone())
            .map_err(|e| Error::Incompatible { path: path.into(), problem: format!("not a points checkpoint ({e})") })
    }
}

/// The trained field of the checkpoint at `path` (a directory or its `checkpoint.json`), with its run description.
pub fn load_field(path: &Path) -> Result<(NeuralSdf, SavedRun)> {
    let Checkpoint { task, weights, .. } = load_checkpoint(path)?;
    let run = SavedRun::from_json(&task, path)?;
    // The initial values are overwritten by the checkpoint's: any generator will do.
    let mut net = SdfNetwork::new(run.network.clone(), Init::Default, &mut rand_pcg::Pcg64::new(0, 0))?;
    load_params(&mut net.params, &weights, path)?;
    Ok((NeuralSdf::new(&net, run.bounds()), run))
}
