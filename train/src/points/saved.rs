//! What a `points` checkpoint holds beyond the weights, and how a network comes back from one.

use crate::checkpoint::{Checkpoint, TensorMap, load_checkpoint};
use crate::model::{NetworkConfig, NeuralSdf, SdfNetwork};
use crate::{Error, Result};
use nsr_autodiff::ParamSet;
use nsr_autodiff::ndarray::Array2;
use nsr_sdf::{Aabb, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The checkpoint's `config` entry: the run's config and the geometry a reader needs to use the network.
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
    /// Whether sphere pretraining has finished.
    pub pretrained: bool,
}

impl SavedRun {
    /// The surface box.
    pub fn bounds(&self) -> Aabb {
        Aabb::new(Vec3::from(self.surface_bounds[0]), Vec3::from(self.surface_bounds[1]))
    }
}

/// Parameters as named tensors (`[in, out]` weights, `[1, out]` biases).
pub fn to_tensors(params: &ParamSet<f32>) -> TensorMap {
    params
        .iter()
        .map(|p| {
            let v = p.value();
            (p.name().to_string(), (vec![v.nrows(), v.ncols()], v.iter().copied().collect()))
        })
        .collect()
}

/// Sets every parameter from `tensors`, which must hold each name with the same shape.
pub fn load_tensors(params: &mut ParamSet<f32>, tensors: &TensorMap, path: &Path) -> Result<()> {
    let names: Vec<String> = params.iter().map(|p| p.name().to_string()).collect();
    for name in names {
        let (shape, data) = tensors
            .get(&name)
            .ok_or_else(|| Error::Incompatible { path: path.into(), problem: format!("no tensor `{name}`") })?;
        let value = Array2::from_shape_vec((shape[0], *shape.get(1).unwrap_or(&1)), data.clone())
            .ok()
            .filter(|_| shape.len() == 2)
            .ok_or_else(|| Error::Incompatible { path: path.into(), problem: format!("tensor `{name}` is not 2-D") })?;
        params
            .set(&name, value)
            .map_err(|e| Error::Incompatible { path: path.into(), problem: format!("tensor `{name}`: {e}") })?;
    }
    Ok(())
}

/// Reads a checkpoint's run description.
pub fn saved_run(ckpt: &Checkpoint, path: &Path) -> Result<SavedRun> {
    serde_json::from_value(ckpt.config.clone())
        .map_err(|e| Error::Incompatible { path: path.into(), problem: format!("not a points checkpoint ({e})") })
}

/// The trained field of the checkpoint at `path` (a directory or its `checkpoint.json`), with its run description.
pub fn load_field(path: &Path) -> Result<(NeuralSdf, SavedRun)> {
    let ckpt = load_checkpoint(path)?;
    let run = saved_run(&ckpt, path)?;
    let mut rng = rand_pcg::Pcg64::new(0, 0);
    let mut net = SdfNetwork::new(run.network.clone(), crate::model::Init::Default, &mut rng)?;
    load_tensors(&mut net.params, &ckpt.weights, path)?;
    Ok((NeuralSdf::new(&net, run.bounds()), run))
}
