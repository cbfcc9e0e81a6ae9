//! The config sections every rendering job shares, in the course's key names: `renderer` (sphere tracing, or
//! volume rendering with its `sampler`), `cameras` (the turntable) and `output` (file names). Each is defined once
//! here, with one set of defaults and one validation, so the render job and every training task read the same
//! keys the same way.

use crate::camera::{UpAxis, surround};
use crate::volume::{DensityKind, VolumeSettings};
use crate::{Camera, Error, Result, Shading, TraceSettings};
use serde::{Deserialize, Serialize};

/// `renderer.type` of a sphere-tracing section.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SphereTracingKind {
    /// `sphere_tracing`.
    SphereTracing,
}

/// `renderer.shading`: how traced hits become colours.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShadingName {
    /// The albedo itself.
    Unlit,
    /// The normal as a colour.
    Normals,
    /// Diffuse under [`Shading::default_lambert`]'s key light.
    Lambert,
    /// That light plus a white highlight.
    Phong,
    /// Diffuse under a light at each camera, so every visible part is lit.
    Headlight,
}

impl ShadingName {
    /// The light model for a frame seen by `camera`.
    pub fn for_camera(self, camera: &Camera) -> Shading {
        let key = Shading::default_lambert();
        match (self, key) {
            (ShadingName::Unlit, _) => Shading::Unlit,
            (ShadingName::Normals, _) => Shading::Normals,
            (ShadingName::Lambert, _) => key,
            (ShadingName::Phong, Shading::Lambert { to_light, ambient }) => {
                Shading::Phong { to_light, ambient, specular: 0.4, shininess: 32.0 }
            }
            (ShadingName::Phong, _) => unreachable!("the key light is a Lambert light"),
            (ShadingName::Headlight, _) => {
                Shading::Lambert { to_light: -camera.ray(camera.width / 2, camera.height / 2).dir, ambient: 0.15 }
            }
        }
    }
}

/// The `renderer` section of a sphere-tracing job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereTracingSection {
    /// `sphere_tracing`.
    #[serde(rename = "type")]
    pub kind: SphereTracingKind,
    /// Most rays evaluated per batch call.
    pub chunk_size: usize,
    /// Start of the rays.
    pub near: f32,
    /// End of the rays.
    pub far: f32,
    /// Field evaluations per ray at most.
    pub max_iters: u32,
    /// Hit threshold.
    #[serde(default = "default_eps")]
    pub eps: f32,
    /// The light model; absent, the job's own (the render job: `unlit`; training previews: `headlight`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shading: Option<ShadingName>,
}

fn default_eps() -> f32 {
    TraceSettings::default().eps
}

impl SphereTracingSection {
    /// The tracer's settings, checked (the one place they are built from a config).
    pub fn settings(&self) -> Result<TraceSettings> {
        let s = TraceSettings {
            near: self.near,
            far: self.far,
            max_iters: self.max_iters,
            eps: self.eps,
            batch_rays: self.chunk_size,
        };
        s.validate()?;
        Ok(s)
    }
}

/// A turntable (SPEC section 2): `views` cameras on a circle of `radius` around the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Turntable {
    /// Frames.
    pub views: usize,
    /// Distance of the eyes from the up axis.
    pub radius: f32,
    /// Focal length in NDC units (the image half-width spans `tan(half-FOV) = 1 / focal`).
    pub focal: f32,
    /// Which world axis is up.
    pub up: UpAxis,
}

impl Turntable {
    /// The course's analytic renders: R = 3, f = 1, up z.
    pub const ANALYTIC: Turntable = Turntable { views: 20, radius: 3.0, focal: 1.0, up: UpAxis::Z };
    /// Point-cloud results: R = 3, f = 2, up y.
    pub const POINT_CLOUD: Turntable = Turntable { views: 20, radius: 3.0, focal: 2.0, up: UpAxis::Y };
    /// VolSDF results: R = 4, f = 2, up z.
    pub const VOLUME: Turntable = Turntable { views: 20, radius: 4.0, focal: 2.0, up: UpAxis::Z };

    /// The cameras for `width x height` frames, checking the section's values (naming their `cameras.` keys).
    pub fn cameras(&self, width: usize, height: usize) -> Result<Vec<Camera>> {
        let positive = |key, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Setting { key, expected: format!("a finite number > 0, got {v}") })
            }
        };
        positive("cameras.radius", self.radius)?;
        positive("cameras.focal", self.focal)?;
        if self.views == 0 {
            return Err(Error::Setting { key: "cameras.num_views", expected: "at least 1 frame".into() });
        }
        surround(self.views, self.radius, self.focal, self.up, width, height)
    }
}

/// The `cameras` section: every key optional, the job's SPEC turntable filling the gaps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CamerasSection {
    /// Frames.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub num_views: Option<usize>,
    /// Distance of the eyes from the up axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Focal length in NDC units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focal: Option<f32>,
    /// `y` or `z`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<UpAxis>,
}

impl CamerasSection {
    /// The turntable: the section's values over the job's `defaults`.
    pub fn turntable(&self, defaults: Turntable) -> Turntable {
        Turntable {
            views: self.num_views.unwrap_or(defaults.views),
            radius: self.radius.unwrap_or(defaults.radius),
            focal: self.focal.unwrap_or(defaults.focal),
            up: self.up.unwrap_or(defaults.up),
        }
    }
}

/// The `output` section of a render job: `<out>/<name>.gif` and `<out>/<name>/frame_NNN.png`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// File stem.
    pub name: String,
    /// GIF frames per second.
    pub fps: u32,
    /// Whether every frame is also written as PNG.
    pub png_frames: bool,
}

impl Default for OutputSection {
    fn default() -> Self {
        Self { name: "part_1".into(), fps: 10, png_frames: true }
    }
}

/// `renderer.type` of a volume-rendering section: `volume_sdf` (the geometry is a signed distance: VolSDF,
/// NeuS) or `volume` (the geometry is a raw density: NeRF).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeKind {
    /// A signed distance turned into density.
    VolumeSdf,
    /// A raw density.
    Volume,
}

/// `renderer.density`: the SDF-to-density conversion of a `volume_sdf` renderer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityName {
    /// VolSDF's Laplace CDF (`renderer.alpha`, `renderer.beta`).
    Volsdf,
    /// NeuS's logistic density `s phi(s d)` (`renderer.s_value`).
    NeusNaive,
    /// NeuS's unbiased alpha from the logistic CDF of consecutive samples (`renderer.s_value`).
    NeusUnbiased,
}

/// The `renderer` section of a volume-rendering job.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VolumeRendererSection {
    /// `volume_sdf` or `volume`.
    #[serde(rename = "type")]
    pub kind: VolumeKind,
    /// Most rays rendered at once.
    pub chunk_size: usize,
    /// Composite onto white instead of black.
    #[serde(default)]
    pub white_background: bool,
    /// VolSDF's density scale.
    #[serde(default = "default_alpha")]
    pub alpha: f32,
    /// VolSDF's Laplace scale (the surface's thickness).
    #[serde(default = "default_beta")]
    pub beta: f32,
    /// The density of a `volume_sdf` renderer (default `volsdf`; the course's `use_neus_naive: true` means
    /// `neus_naive`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<DensityName>,
    /// The course's switch for the naive NeuS density.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub use_neus_naive: bool,
    /// NeuS's sharpness `s`.
    #[serde(default = "default_s")]
    pub s_value: f32,
    /// VolSDF's beta is learned (from `beta`, as `|b| + beta_min` with `b` a parameter), as VolSDF itself does.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub learn_beta: bool,
    /// The floor of a learned beta.
    #[serde(default = "default_beta_min")]
    pub beta_min: f32,
    /// A ray whose transmittance falls below this stops (images; training drops its samples' gradients).
    #[serde(default = "default_termination")]
    pub termination_threshold: f32,
    /// Samples per ray evaluated per field call in images.
    #[serde(default = "default_group")]
    pub group_size: usize,
}

fn default_alpha() -> f32 {
    10.0
}
fn default_beta() -> f32 {
    0.05
}
fn default_s() -> f32 {
    50.0
}
fn default_beta_min() -> f32 {
    1e-4
}
fn default_termination() -> f32 {
    VolumeSettings::default().termination
}
fn default_group() -> usize {
    VolumeSettings::default().group_size
}

/// `sampler.type`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    /// One sample in each of `n_pts_per_ray` equal bins (jittered in training, bin centres in images).
    Stratified,
}

/// The `sampler` section.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplerSection {
    /// `stratified`.
    #[serde(rename = "type")]
    pub kind: SamplerKind,
    /// Stratified samples per ray.
    pub n_pts_per_ray: usize,
    /// Start of the sampled depths.
    pub min_depth: f32,
    /// End of the sampled depths.
    pub max_depth: f32,
    /// Importance samples per ray drawn from the stratified pass's weights (0: none).
    #[serde(default)]
    pub n_importance: usize,
    /// Training evaluates on the tape only the samples whose density matters: a coarse pass without gradients
    /// (empty space answered by an occupancy grid) finds them; the others' optical depth is kept as a constant.
    /// `false` puts every sample on the tape, as the course does.
    #[serde(default = "yes")]
    pub skip_empty: bool,
    /// With `skip_empty`, samples whose optical depth is below this get no gradient (their colour is left out;
    /// they still attenuate the light behind them).
    #[serde(default = "default_skip")]
    pub skip_below: f32,
    /// With `skip_empty`, samples behind the point where a ray's transmittance falls below this get no gradient
    /// either (at most this much of the ray's colour is left out).
    #[serde(default = "default_skip")]
    pub skip_behind: f32,
    /// With `skip_empty`, training steps between rebuilds of the occupancy grid from the current SDF.
    #[serde(default = "default_occupancy_interval")]
    pub occupancy_interval: usize,
    /// Size training batches by their samples rather than their rays: with skipping, each step draws as many rays
    /// as kept about this many samples the step before (`training.batch_size` rays after a checkpoint). Absent:
    /// always `training.batch_size` rays.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples_per_step: Option<usize>,
}

fn yes() -> bool {
    true
}
fn default_skip() -> f32 {
    1e-3
}
fn default_occupancy_interval() -> usize {
    16
}

impl SamplerSection {
    /// Checks the training-only keys (the others are checked with the renderer's, [`VolumeRendererSection::settings`]).
    pub fn validate_skipping(&self) -> Result<()> {
        if !(self.skip_below.is_finite() && (0.0..1.0).contains(&self.skip_below)) {
            return Err(Error::Setting {
                key: "sampler.skip_below",
                expected: format!("an optical depth in [0, 1), got {}", self.skip_below),
            });
        }
        if !(self.skip_behind.is_finite() && (0.0..1.0).contains(&self.skip_behind)) {
            return Err(Error::Setting {
                key: "sampler.skip_behind",
                expected: format!("a transmittance in [0, 1), got {}", self.skip_behind),
            });
        }
        if self.occupancy_interval == 0 {
            return Err(Error::Setting {
                key: "sampler.occupancy_interval",
                expected: "an integer >= 1, got 0".into(),
            });
        }
        if let Some(n) = self.samples_per_step
            && !(64..=1 << 24).contains(&n)
        {
            return Err(Error::Setting {
                key: "sampler.samples_per_step",
                expected: format!("64 to 2^24 samples, got {n}"),
            });
        }
        Ok(())
    }
}

impl VolumeRendererSection {
    /// The density these keys ask for.
    pub fn density(&self) -> DensityKind {
        let name = match (self.kind, self.density, self.use_neus_naive) {
            (VolumeKind::Volume, _, _) => return DensityKind::Nerf,
            (_, Some(d), _) => d,
            (_, None, true) => DensityName::NeusNaive,
            (_, None, false) => DensityName::Volsdf,
        };
        match name {
            DensityName::Volsdf => DensityKind::VolSdf { alpha: self.alpha, beta: self.beta },
            DensityName::NeusNaive => DensityKind::NeusNaive { s: self.s_value },
            DensityName::NeusUnbiased => DensityKind::NeusUnbiased { s: self.s_value },
        }
    }

    /// The volume renderer's settings from this section and `sampler`, checked (the one place they are built).
    pub fn settings(&self, sampler: &SamplerSection) -> Result<VolumeSettings> {
        if self.density.is_some() && self.use_neus_naive {
            return Err(Error::Setting {
                key: "renderer.use_neus_naive",
                expected: "either renderer.density or the course's use_neus_naive, not both".into(),
            });
        }
        if self.learn_beta {
            if !matches!(self.density(), DensityKind::VolSdf { .. }) {
                return Err(Error::Setting {
                    key: "renderer.learn_beta",
                    expected: "the volsdf density (beta is VolSDF's)".into(),
                });
            }
            if !(self.beta_min.is_finite() && self.beta_min > 0.0 && self.beta_min < self.beta) {
                return Err(Error::Setting {
                    key: "renderer.beta_min",
                    expected: format!("a number in (0, renderer.beta = {}), got {}", self.beta, self.beta_min),
                });
            }
        }
        let background = if self.white_background { [1.0; 3] } else { [0.0; 3] };
        let s = VolumeSettings {
            n_pts_per_ray: sampler.n_pts_per_ray,
            n_importance: sampler.n_importance,
            min_depth: sampler.min_depth,
            max_depth: sampler.max_depth,
            chunk_size: self.chunk_size,
            group_size: self.group_size,
            termination: self.termination_threshold,
            background,
            density: self.density(),
        };
        s.validate()?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cameras_fill_gaps_from_the_job_and_name_bad_keys() {
        let s = CamerasSection { focal: Some(1.5), ..Default::default() };
        let t = s.turntable(Turntable::POINT_CLOUD);
        assert_eq!((t.views, t.radius, t.focal, t.up), (20, 3.0, 1.5, UpAxis::Y));
        assert_eq!(t.cameras(8, 8).unwrap().len(), 20);
        let bad = Turntable { radius: -1.0, ..t }.cameras(8, 8).unwrap_err().to_string();
        assert!(bad.contains("cameras.radius"), "{bad}");
        let none = Turntable { views: 0, ..t }.cameras(8, 8).unwrap_err().to_string();
        assert!(none.contains("cameras.num_views"), "{none}");
    }

    #[test]
    fn renderer_settings_are_validated_once() {
        let mut r = SphereTracingSection {
            kind: SphereTracingKind::SphereTracing,
            chunk_size: 8192,
            near: 0.0,
            far: 5.0,
            max_iters: 64,
            eps: default_eps(),
            shading: None,
        };
        assert_eq!(r.settings().unwrap(), TraceSettings::default());
        r.far = 0.0;
        assert!(r.settings().unwrap_err().to_string().contains("renderer.far"));
    }

    #[test]
    fn volume_sections_build_checked_settings() {
        let r: VolumeRendererSection = serde_json::from_value(serde_json::json!({
            "type": "volume_sdf", "chunk_size": 32768, "white_background": false, "alpha": 10.0, "beta": 0.05,
        }))
        .unwrap();
        let sampler = SamplerSection {
            kind: SamplerKind::Stratified,
            n_pts_per_ray: 128,
            min_depth: 2.0,
            max_depth: 6.0,
            n_importance: 0,
            skip_empty: true,
            skip_below: 1e-3,
            skip_behind: 1e-3,
            occupancy_interval: 16,
            samples_per_step: None,
        };
        assert_eq!(r.settings(&sampler).unwrap(), VolumeSettings::default());
        let neus = VolumeRendererSection { use_neus_naive: true, s_value: 20.0, ..r.clone() };
        assert_eq!(neus.density(), DensityKind::NeusNaive { s: 20.0 });
        let both = VolumeRendererSection { density: Some(DensityName::Volsdf), ..neus };
        assert!(both.settings(&sampler).unwrap_err().to_string().contains("renderer.use_neus_naive"));
        let nerf = VolumeRendererSection { kind: VolumeKind::Volume, ..r.clone() };
        assert_eq!(nerf.density(), DensityKind::Nerf);
        let bad = VolumeRendererSection { beta: 0.0, ..r };
        assert!(bad.settings(&sampler).unwrap_err().to_string().contains("renderer.beta"));
        let empty = SamplerSection { n_pts_per_ray: 0, ..sampler };
        assert!(VolumeRendererSection { beta: 0.05, ..bad }.settings(&empty).is_err());
    }

    #[test]
    fn headlight_lights_what_the_camera_sees() {
        let cam =
            Camera::look_at(nsr_sdf::Vec3::new(0.0, -3.0, 0.0), nsr_sdf::Vec3::zeros(), nsr_sdf::Vec3::z(), 1.0, 9, 9)
                .unwrap();
        match ShadingName::Headlight.for_camera(&cam) {
            Shading::Lambert { to_light, .. } => assert!((to_light - nsr_sdf::Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-6),
            other => panic!("{other:?}"),
        }
    }
}
