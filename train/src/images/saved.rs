//! What an image-training checkpoint holds beyond the weights, and how the networks come back from one.

use super::config::ImagesConfig;
use super::density::TrainedDensity;
use crate::checkpoint::{Checkpoint, load_checkpoint, load_params};
use crate::model::{Init, RadianceConfig, RadianceNetwork};
use crate::{Error, Result};
use nsr_render::volume::VolumeSettings;
use nsr_sdf::{Aabb, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint's task description: the run's config and what a reader needs to use the networks.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedImages {
    /// The `train_images` config as the run used it (its renderer and sampler render the networks again).
    pub images: ImagesConfig,
    /// The networks' shape.
    pub network: RadianceConfig,
    /// The box the scene lies in (`data.bounds`).
    pub bounds: [[f32; 3]; 2],
}

impl SavedImages {
    /// The scene box.
    pub fn bounds(&self) -> Aabb {
        Aabb::new(Vec3::from(self.bounds[0]), Vec3::from(self.bounds[1]))
    }

    /// The run's density, its learned beta (if any) registered among `net`'s parameters.
    pub fn density(&self, net: &mut RadianceNetwork) -> Result<TrainedDensity> {
        let kind = self.images.renderer.settings(&self.images.sampler)?.density;
        TrainedDensity::new(&self.images.renderer, kind, &mut net.params)
    }

    /// The volume renderer's settings of the run, with `net`'s learned beta (if any) at its trained value.
    pub fn settings(&self, net: &RadianceNetwork) -> Result<VolumeSettings> {
        let s = self.images.renderer.settings(&self.images.sampler)?;
        let density = TrainedDensity::of(&self.images.renderer, s.density, net);
        Ok(VolumeSettings { density: density.current(&net.params), ..s })
    }

    /// Reads a checkpoint's task description (`saved`, from the checkpoint at `path`).
    pub fn from_json(saved: &serde_json::Value, path: &Path) -> Result<SavedImages> {
        serde_json::from_value(saved.clone()).map_err(|e| Error::Incompatible {
            path: path.into(),
            problem: format!("not an image-training checkpoint ({e})"),
        })
    }
}

/// The trained networks of the checkpoint at `path` (a directory or its `checkpoint.json`), with the run.
pub fn load_networks(path: &Path) -> Result<(RadianceNetwork, SavedImages)> {
    let Checkpoint { task, weights, .. } = load_checkpoint(path)?;
    let run = SavedImages::from_json(&task, path)?;
    // The initial values are overwritten by the checkpoint's: any generator will do.
    let mut net = RadianceNetwork::new(run.network.clone(), Init::Default, &mut rand_pcg::Pcg64::new(0, 0))?;
    run.density(&mut net)?;
    load_params(&mut net.params, &weights, path)?;
    Ok((net, run))
}
