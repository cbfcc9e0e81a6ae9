//! The analytic scenes of `type: render` configs (the `implicit_function` section): one primitive coloured by a
//! constant or the course's rainbow, or a scene of many shapes with a colour each, built and checked once for
//! every command that renders or measures them (the render job, `nsr dataset`, `nsr eval --scene`).

use anyhow::{Context, Result, bail};
use nalgebra::UnitQuaternion;
use nsr_render::rainbow;
use nsr_sdf::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, Plane, RoundedBox, Sphere, Torus,
};
use nsr_sdf::ray::ExactHits;
use nsr_sdf::scene::{Primitive, Scene, Shape};
use nsr_sdf::{Aabb, Sdf, Vec3};
use serde::Deserialize;

#[derive(Deserialize, Debug, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum ImplicitKind {
    SdfSurface,
}

/// The `implicit_function` section of a render config.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct ImplicitFunction {
    #[serde(rename = "type")]
    #[allow(dead_code)]
    kind: ImplicitKind,
    sdf: SdfConfig,
    #[serde(default)]
    feature: Feature,
}

/// A value with the course's `opt` flag (whether it was optimised; rendering ignores it).
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct Param<T> {
    val: T,
    #[serde(default)]
    #[allow(dead_code)]
    opt: bool,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, default)]
struct Feature {
    /// Colour hit points by `clamp(|p - centre|, 0.02, 0.98)`.
    rainbow: bool,
    /// Constant albedo when `rainbow` is false.
    val: [f32; 3],
    #[allow(dead_code)]
    opt: bool,
}

impl Default for Feature {
    fn default() -> Self {
        Self { rainbow: false, val: [1.0; 3], opt: false }
    }
}

#[derive(Deserialize, Debug)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum SdfConfig {
    Sphere {
        center: Param<[f32; 3]>,
        radius: Param<f32>,
    },
    Torus {
        center: Param<[f32; 3]>,
        radii: Param<[f32; 2]>,
    },
    Box {
        center: Param<[f32; 3]>,
        side_lengths: Param<[f32; 3]>,
    },
    /// The pyramid of touching spheres: `levels^2 + ... + 1` of them (55 for 5 levels).
    Pyramid {
        levels: usize,
        radius: f32,
    },
    /// `count` random primitives of every kind, seeded, inside `[-extent, extent]^3`.
    RandomMixed {
        count: usize,
        seed: u64,
        extent: f32,
    },
    /// A list of shapes, each a primitive at the origin, then scaled, rotated and moved.
    Scene {
        shapes: Vec<ShapeConfig>,
    },
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct ShapeConfig {
    shape: PrimitiveConfig,
    #[serde(default = "white")]
    color: [f32; 3],
    /// Rotation as XYZ Euler angles in degrees.
    #[serde(default)]
    rotation_deg: [f32; 3],
    #[serde(default)]
    translation: [f32; 3],
    #[serde(default = "one")]
    scale: f32,
}

fn white() -> [f32; 3] {
    [1.0; 3]
}

fn one() -> f32 {
    1.0
}

#[derive(Deserialize, Debug)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum PrimitiveConfig {
    Sphere { radius: f32 },
    Box { side_lengths: [f32; 3] },
    RoundedBox { side_lengths: [f32; 3], radius: f32 },
    Torus { radii: [f32; 2] },
    CappedCylinder { radius: f32, height: f32 },
    Capsule { a: [f32; 3], b: [f32; 3], radius: f32 },
    Cone { height: f32, bottom_radius: f32, top_radius: f32 },
    Octahedron { size: f32 },
    Ellipsoid { radii: [f32; 3] },
    Plane { normal: [f32; 3], offset: f32 },
}

impl PrimitiveConfig {
    fn build(&self) -> nsr_sdf::Result<Primitive> {
        let o = Vec3::zeros();
        Ok(match *self {
            PrimitiveConfig::Sphere { radius } => Sphere::try_new(o, radius)?.into(),
            PrimitiveConfig::Box { side_lengths } => Cuboid::try_new(o, Vec3::from(side_lengths) * 0.5)?.into(),
            PrimitiveConfig::RoundedBox { side_lengths, radius } => {
                RoundedBox::try_new(o, Vec3::from(side_lengths) * 0.5, radius)?.into()
            }
            PrimitiveConfig::Torus { radii } => Torus::try_new(o, radii[0], radii[1])?.into(),
            PrimitiveConfig::CappedCylinder { radius, height } => {
                CappedCylinder::try_new(o, radius, 0.5 * height)?.into()
            }
            PrimitiveConfig::Capsule { a, b, radius } => Capsule::try_new(a.into(), b.into(), radius)?.into(),
            PrimitiveConfig::Cone { height, bottom_radius, top_radius } => {
                CappedCone::try_new(o, 0.5 * height, bottom_radius, top_radius)?.into()
            }
            PrimitiveConfig::Octahedron { size } => Octahedron::try_new(o, size)?.into(),
            PrimitiveConfig::Ellipsoid { radii } => Ellipsoid::try_new(o, radii.into())?.into(),
            PrimitiveConfig::Plane { normal, offset } => Plane::try_new(normal.into(), offset)?.into(),
        })
    }
}

/// What a config renders: one analytic shape coloured by a constant or the rainbow around its centre, or a
/// scene of many shapes with a colour each.
enum Model {
    Single { sdf: Box<dyn Sdf>, center: Vec3, exact: ExactHits },
    Composed(Box<Scene>),
}

fn finite_point(key: &str, v: [f32; 3]) -> Result<Vec3> {
    if v.iter().all(|x| x.is_finite()) { Ok(Vec3::from(v)) } else { bail!("key `{key}`: expected finite numbers") }
}

fn positive(key: &str, v: f32) -> Result<f32> {
    if v.is_finite() && v > 0.0 { Ok(v) } else { bail!("key `{key}`: expected a finite number > 0, got {v}") }
}

fn build_model(cfg: &SdfConfig) -> Result<Model> {
    const K: &str = "implicit_function.sdf";
    let single = |sdf: Box<dyn Sdf>, center, exact| Ok(Model::Single { sdf, center, exact });
    match cfg {
        SdfConfig::Sphere { center, radius } => {
            let c = finite_point(&format!("{K}.center.val"), center.val)?;
            let r = positive(&format!("{K}.radius.val"), radius.val)?;
            let sphere = Sphere::new(c, r);
            single(Box::new(sphere), c, ExactHits::primitive(&sphere.into()))
        }
        SdfConfig::Torus { center, radii } => {
            let c = finite_point(&format!("{K}.center.val"), center.val)?;
            let major = positive(&format!("{K}.radii.val[0]"), radii.val[0])?;
            let minor = positive(&format!("{K}.radii.val[1]"), radii.val[1])?;
            let torus = Torus::new(c, major, minor);
            single(Box::new(torus), c, ExactHits::primitive(&torus.into()))
        }
        SdfConfig::Box { center, side_lengths } => {
            let c = finite_point(&format!("{K}.center.val"), center.val)?;
            for (i, &s) in side_lengths.val.iter().enumerate() {
                positive(&format!("{K}.side_lengths.val[{i}]"), s)?;
            }
            let cuboid = Cuboid::new(c, Vec3::from(side_lengths.val) * 0.5);
            single(Box::new(cuboid), c, ExactHits::primitive(&cuboid.into()))
        }
        SdfConfig::Pyramid { levels, radius } => {
            Ok(Model::Composed(Box::new(Scene::pyramid(*levels, *radius).with_context(|| format!("key `{K}`"))?)))
        }
        SdfConfig::RandomMixed { count, seed, extent } => Ok(Model::Composed(Box::new(
            Scene::random_mixed(*count, *seed, *extent).with_context(|| format!("key `{K}`"))?,
        ))),
        SdfConfig::Scene { shapes } => {
            let mut items = Vec::with_capacity(shapes.len());
            for (i, s) in shapes.iter().enumerate() {
                let key = format!("{K}.shapes[{i}]");
                let primitive = s.shape.build().with_context(|| format!("key `{key}.shape`"))?;
                let [rx, ry, rz] = s.rotation_deg.map(f32::to_radians);
                let rotation = UnitQuaternion::from_euler_angles(rx, ry, rz);
                let shape = Shape::new(primitive)
                    .try_scaled(s.scale)
                    .with_context(|| format!("key `{key}.scale`"))?
                    .rotated(rotation)
                    .translated(finite_point(&format!("{key}.translation"), s.translation)?);
                items.push((shape, s.color));
            }
            Ok(Model::Composed(Box::new(Scene::new(items).with_context(|| format!("key `{K}.shapes`"))?)))
        }
    }
}

/// A config's scene, built and checked: its distance field and the albedo of its surface points.
pub struct AnalyticScene {
    model: Model,
    rainbow: bool,
    constant: Vec3,
}

impl AnalyticScene {
    /// Builds the scene of `section`, naming the key of the first bad value.
    pub fn new(section: &ImplicitFunction) -> Result<Self> {
        let model = build_model(&section.sdf)?;
        Ok(Self { model, rainbow: section.feature.rainbow, constant: Vec3::from(section.feature.val) })
    }

    /// Its distance field.
    pub fn sdf(&self) -> &dyn Sdf {
        match &self.model {
            Model::Single { sdf, .. } => sdf.as_ref(),
            Model::Composed(scene) => scene.as_ref(),
        }
    }

    /// Its surface's box with a margin of 5% of its diagonal (a few cells of a marching-cubes grid), `None` for
    /// an unbounded field (a plane).
    pub fn padded_bounds(&self) -> Option<Aabb> {
        let b = self.sdf().bounds();
        b.is_finite().then(|| b.padded(0.05 * (b.max - b.min).norm()))
    }

    /// Its scene of many shapes (whose BVH can be bypassed), `None` for a single primitive.
    pub fn scene(&self) -> Option<&Scene> {
        match &self.model {
            Model::Composed(scene) => Some(scene),
            Model::Single { .. } => None,
        }
    }

    /// Its first ray hits in closed form.
    pub fn exact_hits(&self) -> ExactHits {
        match &self.model {
            Model::Single { exact, .. } => exact.clone(),
            Model::Composed(scene) => ExactHits::scene(scene),
        }
    }

    /// The colour of surface point `p` before lighting: the rainbow around the shape's centre (a scene's: its
    /// bounds' centre) when `feature.rainbow`, else a scene shape's own colour or the constant `feature.val`.
    pub fn albedo(&self) -> Box<dyn Fn(Vec3) -> Vec3 + Sync + '_> {
        match (&self.model, self.rainbow) {
            (Model::Single { center, .. }, true) => Box::new(rainbow(*center)),
            (Model::Composed(scene), true) => Box::new(rainbow(scene.bounds().center())),
            (Model::Composed(scene), false) => Box::new(|p: Vec3| Vec3::from(scene.color(scene.nearest(p).1))),
            (Model::Single { .. }, false) => {
                let constant = self.constant;
                Box::new(move |_| constant)
            }
        }
    }
}
