//! The scenes the configs and benchmarks use, built from explicit parameters.

use super::{Rgb, Scene, Shape};
use crate::error::positive;
use crate::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, RoundedBox, Sphere, Torus,
};
use crate::{Error, Result, Vec3};
use nalgebra::{Quaternion, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// A colour of full saturation and value at `hue` in `[0, 1)` (the HSV hexagon).
fn hue(h: f32) -> Rgb {
    let f = |n: f32| {
        let k = (n + h * 6.0) % 6.0;
        1.0 - k.min(4.0 - k).clamp(0.0, 1.0)
    };
    [f(5.0), f(3.0), f(1.0)]
}

/// The most primitives a built scene may hold: 2^20, a thousand times the largest benchmark scene, so that a
/// count typed with too many zeros is a clear error instead of a machine out of memory.
pub const MAX_PRIMITIVES: usize = 1 << 20;

fn check_count(what: String, count: u128) -> Result<()> {
    if count > MAX_PRIMITIVES as u128 {
        let count = u64::try_from(count).unwrap_or(u64::MAX);
        return Err(Error::TooManyPrimitives { what, count, limit: MAX_PRIMITIVES });
    }
    Ok(())
}

impl Scene {
    /// A square pyramid of touching spheres: `levels` layers of `levels^2, (levels-1)^2, ..., 1`
    /// spheres of `radius` (55 for 5 levels), each resting in the hollow of four below it
    /// (layers `radius * sqrt(2)` apart, neighbours `2 radius` apart), centred on the origin with
    /// z up. Coloured by layer along the hue circle.
    ///
    /// `Scene::pyramid(5, 0.3)` spans x and y in `[-1.5, 1.5]` and z in about `[-1.15, 1.15]`,
    /// inside the view of the turntable camera at radius 3, focal 1, eye height 2.
    pub fn pyramid(levels: usize, radius: f32) -> Result<Scene> {
        if levels == 0 {
            return Err(Error::InvalidParameter { name: "levels", requirement: ">= 1", value: 0.0 });
        }
        let r = positive("radius", radius)?;
        // levels (levels + 1) (2 levels + 1) / 6 spheres, checked before any is built.
        let l = levels as u128;
        check_count(format!("levels {levels}"), l * (l + 1) * (2 * l + 1) / 6)?;
        let dz = r * std::f32::consts::SQRT_2;
        let z0 = -0.5 * dz * (levels - 1) as f32;
        let mut items = Vec::new();
        for k in 0..levels {
            let n = levels - k;
            let color = hue(k as f32 / levels as f32);
            for i in 0..n {
                for j in 0..n {
                    let off = |a: usize| (a as f32 - 0.5 * (n - 1) as f32) * 2.0 * r;
                    let c = Vec3::new(off(i), off(j), z0 + k as f32 * dz);
                    items.push((Shape::new(Sphere::try_new(c, r)?), color));
                }
            }
        }
        Scene::new(items)
    }

    /// `n` primitives of every kind but the plane (sphere, box, rounded box, torus, capped
    /// cylinder, capsule, capped cone, octahedron, ellipsoid, in equal shares), each with a
    /// uniformly random rotation, a random uniform scale in `[0.6, 1.4]` and a random colour,
    /// centred uniformly so that every shape lies inside `[-extent, extent]^3`. Deterministic
    /// for a given `seed` (PCG64-MCG).
    ///
    /// Sizes shrink as `n^(-1/3)` (base size `0.6 extent n^(-1/3)`), so the shapes fill a
    /// similar share of the volume (about a tenth) at any `n`: with `extent = 1.5`, 1000 shapes
    /// have a base size near 0.09 and 10000 near 0.042, a dense cloud in the turntable view.
    pub fn random_mixed(n: usize, seed: u64, extent: f32) -> Result<Scene> {
        if n == 0 {
            return Err(Error::EmptyScene);
        }
        check_count(format!("count {n}"), n as u128)?;
        let extent = positive("extent", extent)?;
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let s = 0.6 * extent / (n as f32).cbrt();
        // Every primitive below fits in a ball of radius sqrt(3) s; times the largest scale 1.4
        // that is under 2.5 s, which keeps the placed shape inside the cube.
        let margin = 2.5 * s;
        let mut items = Vec::with_capacity(n);
        for i in 0..n {
            let mut u = |lo: f32, hi: f32| lo + (hi - lo) * rng.random::<f32>();
            let o = Vec3::zeros();
            let shape = match i % 9 {
                0 => Shape::new(Sphere::try_new(o, s)?),
                1 => Shape::new(Cuboid::try_new(o, Vec3::new(u(0.5, 1.0), u(0.5, 1.0), u(0.5, 1.0)) * s)?),
                2 => {
                    let half = Vec3::new(u(0.6, 1.0), u(0.6, 1.0), u(0.6, 1.0)) * s;
                    Shape::new(RoundedBox::try_new(o, half, 0.3 * half.min())?)
                }
                3 => Shape::new(Torus::try_new(o, 0.7 * s, 0.7 * s * u(0.2, 0.4))?),
                4 => Shape::new(CappedCylinder::try_new(o, u(0.4, 0.8) * s, u(0.5, 1.0) * s)?),
                5 => {
                    Shape::new(Capsule::try_new(Vec3::new(0.0, 0.0, -0.6 * s), Vec3::new(0.0, 0.0, 0.6 * s), 0.4 * s)?)
                }
                6 => Shape::new(CappedCone::try_new(o, 0.8 * s, 0.8 * s, u(0.0, 0.4) * s)?),
                7 => Shape::new(Octahedron::try_new(o, s)?),
                _ => Shape::new(Ellipsoid::try_new(o, Vec3::new(u(0.4, 1.0), u(0.4, 1.0), u(0.4, 1.0)) * s)?),
            };
            let (u1, u2, u3) = (rng.random::<f32>(), rng.random::<f32>(), rng.random::<f32>());
            let tau = std::f32::consts::TAU;
            // Shoemake's uniform random rotation.
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let q =
                Quaternion::new(b * (tau * u3).cos(), a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin());
            let scale = 0.6 + 0.8 * rng.random::<f32>();
            let mut c = || (2.0 * rng.random::<f32>() - 1.0) * (extent - margin).max(0.0);
            let center = Vec3::new(c(), c(), c());
            let color = [
                0.15 + 0.85 * rng.random::<f32>(),
                0.15 + 0.85 * rng.random::<f32>(),
                0.15 + 0.85 * rng.random::<f32>(),
            ];
            let placed = shape.rotated(UnitQuaternion::new_normalize(q)).scaled(scale).translated(center);
            items.push((placed, color));
        }
        Scene::new(items)
    }
}
