//! The scenes of the reference fixtures, read from `verify/refs/scenes.json` (the file the Python generator reads),
//! and built as the toolkit's own distance fields, so both sides draw the same geometry from one description.

use anyhow::{Context, Result, bail};
use nalgebra::{Unit, UnitQuaternion};
use nsr_sdf::Sdf;
use nsr_sdf::Vec3;
use nsr_sdf::ops::{SdfExt, Union};
use nsr_sdf::primitives::{Cuboid, Sphere, Torus};
use nsr_sdf::scene::{Primitive, Scene, Shape};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The whole `scenes.json`.
#[derive(Clone, Debug, Deserialize)]
pub struct ScenesFile {
    /// Diffuse albedo of every surface (linear RGB).
    pub albedo: [f32; 3],
    /// Mitsuba's near-clip distance (its depth AOV is measured from there).
    pub near_clip: f32,
    /// Scenes by name.
    pub scenes: BTreeMap<String, SceneSpec>,
    /// Views (scene, camera, size) by name.
    pub views: Vec<ViewSpec>,
}

/// One scene: disjoint primitives (each view's light is in its fixture note).
#[derive(Clone, Debug, Deserialize)]
pub struct SceneSpec {
    /// The primitives, united.
    pub primitives: Vec<PrimSpec>,
}

/// One view of a scene (the camera is resolved in the fixture's note).
#[derive(Clone, Debug, Deserialize)]
pub struct ViewSpec {
    /// Fixture directory name.
    pub name: String,
    /// Scene name.
    pub scene: String,
}

/// A primitive in its own frame, optionally placed by a similarity transform.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum PrimSpec {
    /// `|p - center| - radius`.
    Sphere {
        /// Centre.
        center: [f32; 3],
        /// Radius.
        radius: f32,
        /// Placement.
        transform: Option<TransformSpec>,
    },
    /// Torus about the z axis.
    Torus {
        /// Centre.
        center: [f32; 3],
        /// Ring radius.
        major: f32,
        /// Tube radius.
        minor: f32,
        /// Placement.
        transform: Option<TransformSpec>,
    },
    /// Axis-aligned box.
    Box {
        /// Centre.
        center: [f32; 3],
        /// Half extents.
        half: [f32; 3],
        /// Placement.
        transform: Option<TransformSpec>,
    },
}

/// `p_world = translate + scale * R(rotate_axis, rotate_deg) p_local`.
#[derive(Clone, Debug, Deserialize)]
pub struct TransformSpec {
    /// Uniform scale.
    #[serde(default = "one")]
    pub scale: f32,
    /// Rotation axis (any length).
    #[serde(default = "z_axis")]
    pub rotate_axis: [f32; 3],
    /// Rotation angle in degrees.
    #[serde(default)]
    pub rotate_deg: f32,
    /// Translation.
    #[serde(default)]
    pub translate: [f32; 3],
}

fn one() -> f32 {
    1.0
}

fn z_axis() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}

impl ScenesFile {
    /// Reads and parses a `scenes.json`.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// The scene of that name.
    pub fn scene(&self, name: &str) -> Result<&SceneSpec> {
        self.scenes.get(name).with_context(|| format!("no scene {name:?} in scenes.json"))
    }
}

impl TransformSpec {
    fn rotation(&self) -> Result<UnitQuaternion<f32>> {
        let axis = Vec3::from(self.rotate_axis);
        if axis.norm() == 0.0 {
            bail!("rotate_axis is zero");
        }
        Ok(UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), self.rotate_deg.to_radians()))
    }
}

impl PrimSpec {
    fn transform(&self) -> Option<&TransformSpec> {
        match self {
            PrimSpec::Sphere { transform, .. }
            | PrimSpec::Torus { transform, .. }
            | PrimSpec::Box { transform, .. } => transform.as_ref(),
        }
    }

    fn primitive(&self) -> Primitive {
        match self {
            PrimSpec::Sphere { center, radius, .. } => Sphere::new(Vec3::from(*center), *radius).into(),
            PrimSpec::Torus { center, major, minor, .. } => Torus::new(Vec3::from(*center), *major, *minor).into(),
            PrimSpec::Box { center, half, .. } => Cuboid::new(Vec3::from(*center), Vec3::from(*half)).into(),
        }
    }

    /// The primitive as a field built from the `ops` combinators: `scale`, then `rotate`, then `translate`.
    pub fn ops_field(&self) -> Result<Box<dyn Sdf>> {
        let base: Box<dyn Sdf> = match self {
            PrimSpec::Sphere { center, radius, .. } => Box::new(Sphere::new(Vec3::from(*center), *radius)),
            PrimSpec::Torus { center, major, minor, .. } => Box::new(Torus::new(Vec3::from(*center), *major, *minor)),
            PrimSpec::Box { center, half, .. } => Box::new(Cuboid::new(Vec3::from(*center), Vec3::from(*half))),
        };
        Ok(match self.transform() {
            None => base,
            Some(x) => Box::new(base.scale(x.scale).rotate(x.rotation()?).translate(Vec3::from(x.translate))),
        })
    }

    /// The primitive as a BVH scene [`Shape`] with the same placement.
    pub fn shape(&self) -> Result<Shape> {
        let shape = Shape::new(self.primitive());
        Ok(match self.transform() {
            None => shape,
            Some(x) => shape.scaled(x.scale).rotated(x.rotation()?).translated(Vec3::from(x.translate)),
        })
    }
}

/// How a scene is assembled into one field: the two ways the toolkit can draw it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Build {
    /// Nested `ops` combinators (`Union` of `Translate(Rotate(Scale(primitive)))`).
    Ops,
    /// The BVH [`Scene`] of [`Shape`]s (what the `composed` config renders through).
    Bvh,
}

impl Build {
    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Build::Ops => "ops",
            Build::Bvh => "bvh",
        }
    }
}

impl SceneSpec {
    /// The scene as one distance field.
    pub fn field(&self, build: Build) -> Result<Box<dyn Sdf>> {
        if self.primitives.is_empty() {
            bail!("a scene needs at least one primitive");
        }
        match build {
            Build::Ops => {
                let mut parts = self.primitives.iter().map(PrimSpec::ops_field);
                let first = parts.next().expect("checked non-empty")?;
                parts.try_fold(first, |acc, next| Ok(Box::new(Union::new(acc, next?)) as Box<dyn Sdf>))
            }
            Build::Bvh => {
                let items = self.primitives.iter().map(|p| Ok((p.shape()?, [1.0, 1.0, 1.0]))).collect::<Result<_>>()?;
                Ok(Box::new(Scene::new(items).context("building the BVH scene")?))
            }
        }
    }
}
