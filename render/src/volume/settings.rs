//! The settings of a volume render, under the course's config keys.

use super::density::DensityKind;
use super::sampler::Stratified;
use crate::{Error, Result};

/// How rays are sampled, how densities are turned into pixels and how images are cut into work. The defaults
/// are the SPEC `volsdf` values (128 stratified samples in depth `[2, 6]`, chunk 32768, alpha 10, beta 0.05,
/// black background).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeSettings {
    /// Stratified samples per ray (`sampler.n_pts_per_ray`).
    pub n_pts_per_ray: usize,
    /// Importance samples per ray from the stratified pass's weights, 0 for none (`sampler.n_importance`).
    pub n_importance: usize,
    /// Start of the sampled depth range (`sampler.min_depth`).
    pub min_depth: f32,
    /// End of the sampled depth range (`sampler.max_depth`).
    pub max_depth: f32,
    /// Most rays rendered at once (`renderer.chunk_size`); chunks are made smaller when that balances threads
    /// better.
    pub chunk_size: usize,
    /// Samples per ray evaluated per field call in images (`renderer.group_size`): rays that became opaque are
    /// dropped between groups, so a ray evaluates up to a group's worth past the point where it stopped mattering,
    /// and every group is a round of calls. 16: on a trained `volsdf_fast` lego (alpha 100) groups of 32 evaluated
    /// 281k samples a 128 x 128 view, 68k of them past termination, and 16 evaluated 239k in 0.86x the time; 8
    /// evaluated 226k in twice the rounds, no faster (docs/benchmarks.md).
    pub group_size: usize,
    /// A ray whose transmittance falls below this stops sampling (`renderer.termination_threshold`); what it
    /// would still have gathered is at most this much weight. 0 never stops early.
    pub termination: f32,
    /// Colour behind everything (`renderer.background`; the course's `white_background` is `[1, 1, 1]`).
    pub background: [f32; 3],
    /// The density (`renderer.alpha`, `renderer.beta` or `renderer.s_value`).
    pub density: DensityKind,
}

impl Default for VolumeSettings {
    fn default() -> Self {
        Self {
            n_pts_per_ray: 128,
            n_importance: 0,
            min_depth: 2.0,
            max_depth: 6.0,
            chunk_size: 32768,
            group_size: 16,
            termination: 1e-4,
            background: [0.0; 3],
            density: DensityKind::VolSdf { alpha: 10.0, beta: 0.05 },
        }
    }
}

/// The most samples of either kind a ray may take: far beyond any useful quadrature (a 1024-sample render is the
/// fronts' reference), low enough that a ray's samples always fit in memory.
pub const MAX_SAMPLES: usize = 1 << 16;

impl VolumeSettings {
    /// Checks every setting's range, naming the config key of the first one out of range.
    pub fn validate(&self) -> Result<()> {
        let bad = |key, expected: String| Err(Error::Setting { key, expected });
        if !(1..=MAX_SAMPLES).contains(&self.n_pts_per_ray) {
            return bad(
                "sampler.n_pts_per_ray",
                format!("an integer in 1..={MAX_SAMPLES}, got {}", self.n_pts_per_ray),
            );
        }
        if self.n_importance > MAX_SAMPLES {
            return bad("sampler.n_importance", format!("an integer in 0..={MAX_SAMPLES}, got {}", self.n_importance));
        }
        if !(self.min_depth.is_finite() && self.min_depth >= 0.0) {
            return bad("sampler.min_depth", format!("a finite number >= 0, got {}", self.min_depth));
        }
        if !(self.max_depth.is_finite() && self.max_depth > self.min_depth) {
            let expected = format!("a finite number > sampler.min_depth ({}), got {}", self.min_depth, self.max_depth);
            return bad("sampler.max_depth", expected);
        }
        if self.chunk_size == 0 {
            return bad("renderer.chunk_size", "an integer > 0, got 0".into());
        }
        if self.group_size == 0 {
            return bad("renderer.group_size", "an integer > 0, got 0".into());
        }
        if !(self.termination.is_finite() && (0.0..1.0).contains(&self.termination)) {
            return bad("renderer.termination_threshold", format!("a number in [0, 1), got {}", self.termination));
        }
        if !self.background.iter().all(|c| c.is_finite()) {
            return bad("renderer.background", format!("finite colours, got {:?}", self.background));
        }
        self.density.validate()
    }

    /// The stratified sampler of these settings.
    pub fn stratified(&self) -> Stratified {
        Stratified { n: self.n_pts_per_ray, near: self.min_depth, far: self.max_depth }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_of(s: VolumeSettings) -> String {
        match s.validate() {
            Err(Error::Setting { key, .. }) => key.to_string(),
            other => panic!("expected a setting error, got {other:?}"),
        }
    }

    #[test]
    fn each_bad_value_names_its_key() {
        let d = VolumeSettings::default();
        d.validate().unwrap();
        assert_eq!(key_of(VolumeSettings { n_pts_per_ray: 0, ..d }), "sampler.n_pts_per_ray");
        assert_eq!(key_of(VolumeSettings { min_depth: f32::NAN, ..d }), "sampler.min_depth");
        assert_eq!(key_of(VolumeSettings { max_depth: 2.0, ..d }), "sampler.max_depth");
        assert_eq!(key_of(VolumeSettings { max_depth: f32::INFINITY, ..d }), "sampler.max_depth");
        assert_eq!(key_of(VolumeSettings { chunk_size: 0, ..d }), "renderer.chunk_size");
        assert_eq!(key_of(VolumeSettings { group_size: 0, ..d }), "renderer.group_size");
        assert_eq!(key_of(VolumeSettings { termination: 1.0, ..d }), "renderer.termination_threshold");
        assert_eq!(key_of(VolumeSettings { background: [0.0, f32::NAN, 0.0], ..d }), "renderer.background");
        let vol = |alpha, beta| VolumeSettings { density: DensityKind::VolSdf { alpha, beta }, ..d };
        assert_eq!(key_of(vol(f32::INFINITY, 0.05)), "renderer.alpha");
        assert_eq!(key_of(vol(10.0, 0.0)), "renderer.beta");
        assert_eq!(key_of(vol(10.0, -1.0)), "renderer.beta");
        assert_eq!(key_of(VolumeSettings { density: DensityKind::NeusNaive { s: 0.0 }, ..d }), "renderer.s_value");
        assert_eq!(
            key_of(VolumeSettings { density: DensityKind::NeusUnbiased { s: f32::NAN }, ..d }),
            "renderer.s_value"
        );
        let e = VolumeSettings { min_depth: 3.0, max_depth: 2.0, ..d }.validate().unwrap_err().to_string();
        assert_eq!(e, "invalid setting `sampler.max_depth`: a finite number > sampler.min_depth (3), got 2");
        assert!(!e.contains('\n'), "one-line errors");
    }
}
