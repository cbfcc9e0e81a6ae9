//! The `train_images` job's configuration (VolSDF, NeuS, NeRF), in the course's section and key names (`data`,
//! `renderer`, `sampler`, `training`, `implicit_function`) plus the toolkit's additions, each with its default.
//! `renderer`, `sampler`, `cameras` and `training` are the sections every job shares ([`nsr_render::config`],
//! [`crate::config`]).

use crate::config::{TrainingConfig, data_dir};
use crate::data::posed::PosedOptions;
use crate::model::{Activation, HashGrid, RadianceConfig};
use crate::{Error, Result};
use nsr_render::config::{CamerasSection, SamplerSection, VolumeRendererSection};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A `type: train_images` config.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImagesConfig {
    /// Seed of every random choice (initialisation, views, batches, samples).
    pub seed: u64,
    /// The job type (`train_images`).
    #[serde(rename = "type")]
    pub kind: String,
    /// The posed images.
    pub data: ImagesData,
    /// The volume renderer and its density.
    pub renderer: VolumeRendererSection,
    /// Where along each ray samples go.
    pub sampler: SamplerSection,
    /// The preview turntables (default: the SPEC VolSDF cameras, R = 4, f = 2, up z).
    #[serde(default, skip_serializing_if = "is_default")]
    pub cameras: CamerasSection,
    /// The optimisation.
    pub training: TrainingConfig,
    /// The networks.
    pub implicit_function: RadianceSection,
}

/// Where the posed images come from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImagesData {
    /// `[width, height]` every view is resampled to, and the renders' size.
    pub image_size: [usize; 2],
    /// The NeRF-synthetic folder, relative to `data_dir` unless absolute (the course's `dataset_name`).
    #[serde(default = "lego", alias = "dataset_name")]
    pub dataset_path: PathBuf,
    /// Folder of the data; empty means `$NSR_DATA`, else `../shared/data`.
    #[serde(default)]
    pub data_dir: PathBuf,
    /// Which `transforms_<split>.json` trains.
    #[serde(default = "train_split")]
    pub split: String,
    /// Train on this many views, drawn once with the seed from those not held out (all when absent).
    #[serde(default)]
    pub num_views: Option<usize>,
    /// Hold out every K-th view (0, K, 2K, ...) for the PSNR timeline (none when absent).
    #[serde(default)]
    pub holdout_every: Option<usize>,
    /// The box `[[x0, y0, z0], [x1, y1, z1]]` the scene lies in: rays that miss it render the background, the mesh
    /// and the occupancy grid cover it (default `[-1.5, 1.5]^3`, which holds the NeRF-synthetic objects).
    #[serde(default = "scene_bounds")]
    pub bounds: [[f32; 3]; 2],
}

/// The course's `implicit_function` section for image training: a `neural_surface` (VolSDF, NeuS: the trunk's
/// first output a signed distance) or a `nerf` (a raw density). The NeRF assignment's key names (`n_layers_xyz`,
/// `n_hidden_neurons_xyz`, `append_xyz`, `n_hidden_neurons_dir`) are accepted for the same things.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadianceSection {
    /// `neural_surface` or `nerf`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Harmonic frequencies of the point's encoding.
    pub n_harmonic_functions_xyz: usize,
    /// Hidden layers of the trunk (the distance MLP).
    #[serde(alias = "n_layers_xyz")]
    pub n_layers_distance: usize,
    /// Their width.
    #[serde(alias = "n_hidden_neurons_xyz")]
    pub n_hidden_neurons_distance: usize,
    /// Trunk layers whose input gets the encoding appended.
    #[serde(default, alias = "append_xyz")]
    pub append_distance: Vec<usize>,
    /// Hidden layers of the colour head.
    pub n_layers_color: usize,
    /// Their width.
    #[serde(alias = "n_hidden_neurons_dir")]
    pub n_hidden_neurons_color: usize,
    /// Colour-head layers whose input gets the head's input appended.
    #[serde(default)]
    pub append_color: Vec<usize>,
    /// Width of the trunk's feature (default: the trunk's width).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feature_width: Option<usize>,
    /// Harmonic frequencies of the view direction given to the colour head (absent: not an input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub n_harmonic_functions_dir: Option<usize>,
    /// Whether the colour head sees the surface normal (IDR, VolSDF).
    #[serde(default)]
    pub color_normal: bool,
    /// Hidden non-linearity.
    #[serde(default = "relu")]
    pub activation: Activation,
    /// A multiresolution hash grid over `data.bounds` whose features the trunk sees before the harmonic
    /// encoding (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hash_grid: Option<HashGridSection>,
}

/// The `implicit_function.hash_grid` keys, in instant-NGP's names.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HashGridSection {
    /// Grid levels.
    pub n_levels: usize,
    /// Learned features per corner and level.
    pub n_features_per_level: usize,
    /// `log2` of each level's table rows.
    pub log2_hashmap_size: u32,
    /// Cells along each side of the box at the coarsest level.
    pub base_resolution: f64,
    /// Resolution factor between consecutive levels.
    pub per_level_scale: f64,
    /// Coarse to fine: only the coarsest this many levels learn at first (absent: all of them)...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_levels: Option<usize>,
    /// ... and one more level starts every this many steps.
    #[serde(default)]
    pub level_every_steps: u64,
}

impl HashGridSection {
    /// Levels that learn at the step after `steps` steps (coarse to fine).
    pub fn active_levels(&self, steps: u64) -> usize {
        match self.start_levels {
            None => self.n_levels,
            Some(start) => {
                let added = steps.checked_div(self.level_every_steps).unwrap_or(u64::MAX);
                (start as u64).saturating_add(added).min(self.n_levels as u64) as usize
            }
        }
    }
}

fn scene_bounds() -> [[f32; 3]; 2] {
    [[-1.5; 3], [1.5; 3]]
}
fn lego() -> PathBuf {
    PathBuf::from("lego")
}
fn train_split() -> String {
    "train".into()
}
fn relu() -> Activation {
    Activation::Relu
}
fn is_default(c: &CamerasSection) -> bool {
    *c == CamerasSection::default()
}

impl RadianceSection {
    /// The networks this section describes; a hash grid spans `bounds`.
    pub fn network(&self, bounds: [[f32; 3]; 2]) -> RadianceConfig {
        RadianceConfig {
            harmonic_freqs: self.n_harmonic_functions_xyz,
            trunk_layers: self.n_layers_distance,
            trunk_width: self.n_hidden_neurons_distance,
            trunk_skips: self.append_distance.clone(),
            feature_width: self.feature_width.unwrap_or(self.n_hidden_neurons_distance),
            activation: self.activation,
            colour_layers: self.n_layers_color,
            colour_width: self.n_hidden_neurons_color,
            colour_skips: self.append_color.clone(),
            direction_freqs: self.n_harmonic_functions_dir,
            normal_input: self.color_normal,
            hash_grid: self.hash_grid.as_ref().map(|h| HashGrid {
                levels: h.n_levels,
                features: h.n_features_per_level,
                log2_table: h.log2_hashmap_size,
                base_resolution: h.base_resolution,
                growth: h.per_level_scale,
                bounds,
            }),
        }
    }
}

impl ImagesConfig {
    /// Checks every range no file is needed for, naming the key of the first bad value.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, expected: String| Err(Error::Config { key: key.into(), expected });
        let [w, h] = self.data.image_size;
        if w == 0 || h == 0 {
            return bad("data.image_size", format!("two integers > 0, got [{w}, {h}]"));
        }
        let sdf = self.renderer.kind == nsr_render::config::VolumeKind::VolumeSdf;
        match (self.implicit_function.kind.as_str(), sdf) {
            ("neural_surface", true) | ("nerf", false) => {}
            (kind, _) => {
                let want =
                    if sdf { "neural_surface (renderer.type volume_sdf)" } else { "nerf (renderer.type volume)" };
                return bad("implicit_function.type", format!("{want}, got {kind}"));
            }
        }
        let [lo, hi] = self.data.bounds;
        if !(0..3).all(|j| lo[j].is_finite() && hi[j].is_finite() && lo[j] < hi[j]) {
            return bad(
                "data.bounds",
                format!("[[x0, y0, z0], [x1, y1, z1]] with each min < max, got {:?}", self.data.bounds),
            );
        }
        if self.training.normal_weight != 0.0 {
            return bad("training.normal_weight", "0 (image training has no normals to fit)".into());
        }
        self.renderer.settings(&self.sampler)?;
        self.sampler.validate_skipping()?;
        self.training.validate()?;
        self.network().validate("implicit_function")?;
        if let Some(h) = &self.implicit_function.hash_grid
            && let Some(start) = h.start_levels
        {
            if !(1..=h.n_levels).contains(&start) {
                return bad("implicit_function.hash_grid.start_levels", format!("1 to n_levels, got {start}"));
            }
            if start < h.n_levels && h.level_every_steps == 0 {
                return bad("implicit_function.hash_grid.level_every_steps", "steps >= 1 between levels".into());
            }
        }
        Ok(())
    }

    /// The networks of `implicit_function` (a hash grid spans `data.bounds`).
    pub fn network(&self) -> RadianceConfig {
        self.implicit_function.network(self.data.bounds)
    }

    /// The scene box (`data.bounds`).
    pub fn scene_bounds(&self) -> nsr_sdf::Aabb {
        let [lo, hi] = self.data.bounds;
        nsr_sdf::Aabb::new(lo.into(), hi.into())
    }

    /// Whether the geometry is a signed distance (VolSDF, NeuS), so it has a surface to mesh and trace.
    pub fn has_surface(&self) -> bool {
        self.renderer.kind == nsr_render::config::VolumeKind::VolumeSdf
    }

    /// The dataset folder: `data.dataset_path` in the data folder ([`data_dir`]).
    pub fn dataset_dir(&self) -> PathBuf {
        data_dir(&self.data.data_dir).join(&self.data.dataset_path)
    }

    /// How the dataset is loaded.
    pub fn posed_options(&self) -> PosedOptions {
        PosedOptions {
            split: self.data.split.clone(),
            image_size: self.data.image_size,
            background: if self.renderer.white_background { [1.0; 3] } else { [0.0; 3] },
            num_views: self.data.num_views,
            holdout_every: self.data.holdout_every,
            seed: self.seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::HashGridSection;

    #[test]
    fn levels_start_coarse_to_fine() {
        let h = HashGridSection {
            n_levels: 16,
            n_features_per_level: 2,
            log2_hashmap_size: 16,
            base_resolution: 16.0,
            per_level_scale: 1.26,
            start_levels: Some(4),
            level_every_steps: 100,
        };
        assert_eq!([0, 99, 100, 1150, 5000].map(|s| h.active_levels(s)), [4, 4, 5, 15, 16]);
        assert_eq!(HashGridSection { start_levels: None, ..h }.active_levels(0), 16);
    }
}
