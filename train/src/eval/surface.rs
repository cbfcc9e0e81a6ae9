use nsr_render::mesh::{MarchingCubes, Mesh};
use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::{Chamfer, MeshDistance, Result};

/// Newton steps `p <- p - d(p) n(p)` taking each mesh sample onto the surface: one is exact for an exact distance
/// (the step is the distance along the gradient to the nearest surface point); the second tightens fields that
/// only bound the distance (an ellipsoid, a smooth union).
const PROJECTION_STEPS: usize = 2;

/// The zero level set of an analytic field, as a reference for Chamfer distances (SPEC section 4) of a
/// reconstructed surface: points about uniform by area and on the surface to f32 rounding.
///
/// The points are drawn in two steps. First a marching-cubes mesh of the field, sampled by area
/// ([`Mesh::sample_surface`]): that covers the surface evenly whatever its shape, which projecting random points
/// from the volume would not (they would crowd where the surface is convex towards them). Its triangles are chords,
/// off the surface by up to about `h^2 kappa / 8` for grid spacing `h` and curvature `kappa`, so each sample is then
/// projected onto the surface with the field's distance and normal (two Newton steps), which removes that error
/// for exact distances. The area density keeps the mesh's, whose error is of the same small order.
pub struct ReferenceSurface<'a, S: Sdf + ?Sized> {
    sdf: &'a S,
    mesh: Mesh,
}

impl<'a, S: Sdf + ?Sized> ReferenceSurface<'a, S> {
    /// Meshes `sdf` at `resolution` samples per axis over `bounds` (which should hold the surface with a margin:
    /// the surface is cut where it leaves them).
    pub fn new(sdf: &'a S, bounds: Aabb, resolution: usize) -> Result<Self> {
        Ok(Self { sdf, mesh: MarchingCubes::new(resolution, bounds).extract(sdf)? })
    }

    /// The bounding box of the surface (of the mesh's vertices, which lie on it to the mesh's accuracy).
    pub fn extent(&self) -> Aabb {
        Aabb::from_points(self.mesh.vertices.iter().copied())
    }

    /// `n` points on the surface, drawn with a generator seeded by `seed` (the same seed gives the same points).
    pub fn sample(&self, n: usize, seed: u64) -> Result<Vec<Vec3>> {
        let mut points = self.mesh.sample_surface(n, &mut Pcg64::seed_from_u64(seed))?;
        let (mut d, mut g) = (vec![0.0; n], vec![Vec3::zeros(); n]);
        for _ in 0..PROJECTION_STEPS {
            let coord = |a: usize| points.iter().map(|p| p[a]).collect::<Vec<f32>>();
            let (x, y, z) = (coord(0), coord(1), coord(2));
            let batch = Points::new(&x, &y, &z);
            self.sdf.distance_batch(batch, &mut d);
            self.sdf.normal_batch(batch, &mut g);
            for ((p, d), g) in points.iter_mut().zip(&d).zip(&g) {
                let next = *p - g * *d;
                // A vanishing normal (a medial point) or a non-finite answer leaves the mesh's point.
                if next.iter().all(|v| v.is_finite()) {
                    *p = next;
                }
            }
        }
        Ok(points)
    }

    /// The two-sided distance between `mesh` and this surface, without a sampling floor: `forward` is the mean
    /// |field| at `n` area-weighted samples of `mesh` (their distance to the surface, exact for exact
    /// distances), `backward` the mean distance from `n` points of the surface ([`Self::sample`]) to the mesh's
    /// triangles ([`MeshDistance`]), `chamfer` their average. Both draws are seeded by `seed`.
    pub fn mesh_error(&self, mesh: &Mesh, n: usize, seed: u64) -> Result<Chamfer> {
        let on_mesh = mesh.sample_surface(n, &mut Pcg64::seed_from_u64(seed))?;
        let coord = |a: usize| on_mesh.iter().map(|p| p[a]).collect::<Vec<f32>>();
        let (x, y, z) = (coord(0), coord(1), coord(2));
        let mut d = vec![0.0; on_mesh.len()];
        self.sdf.distance_batch(Points::new(&x, &y, &z), &mut d);
        let forward = d.iter().map(|v| v.abs() as f64).sum::<f64>() / d.len().max(1) as f64;
        let backward = MeshDistance::new(mesh).mean(&self.sample(n, seed)?);
        Ok(Chamfer { forward, backward, chamfer: 0.5 * (forward + backward) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_sdf::primitives::{Cuboid, Torus};

    #[test]
    fn samples_lie_on_the_surface_and_cover_it_evenly() {
        // A torus of radii (1, 0.25) meshed coarsely (h = 0.1): the chords' error is ~h^2 / (8 r) = 5e-3.
        let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
        let bounds = Aabb::new(Vec3::new(-1.5, -1.5, -0.5), Vec3::new(1.5, 1.5, 0.5));
        let surface = ReferenceSurface::new(&torus, bounds, 31).unwrap();
        let points = surface.sample(4000, 3).unwrap();
        let mesh_points = surface.mesh.sample_surface(4000, &mut Pcg64::seed_from_u64(3)).unwrap();
        let worst = |p: &[Vec3]| p.iter().map(|&p| torus.distance(p).abs()).fold(0.0, f32::max);
        eprintln!("torus: mesh samples off by up to {}, projected {}", worst(&mesh_points), worst(&points));
        // Exact distances project in one step, to f32 rounding of coordinates ~1.
        assert!(worst(&points) < 1e-6, "projected {}", worst(&points));
        assert!(worst(&mesh_points) > 1e-3, "the mesh alone is off by its chords: {}", worst(&mesh_points));
        // Uniform by area on the torus: the share on the outer half (|xy| > 1) is (R + 2r/pi) / (2R) = 0.580.
        let outer = points.iter().filter(|p| p.xy().norm() > 1.0).count() as f64 / 4000.0;
        assert!((outer - 0.580).abs() < 0.03, "outer share {outer}");
        assert_eq!(points, surface.sample(4000, 3).unwrap(), "seeded");
        let e = surface.extent();
        assert!((e.max - Vec3::new(1.25, 1.25, 0.25)).amax() < 0.01 && (e.min + e.max).amax() < 0.01, "{e:?}");
    }

    #[test]
    fn a_finer_mesh_is_nearer_the_surface() {
        // Chords of a sphere of radius 1 meshed at spacing h sit about h^2 / 8 inside it: the error falls about
        // fourfold as h halves, and both directions see it.
        let sphere = nsr_sdf::primitives::Sphere::new(Vec3::zeros(), 1.0);
        let bounds = Aabb::new(Vec3::repeat(-1.3), Vec3::repeat(1.3));
        let surface = ReferenceSurface::new(&sphere, bounds, 40).unwrap();
        let error = |res| surface.mesh_error(&MarchingCubes::new(res, bounds).extract(&sphere).unwrap(), 2000, 1);
        let (coarse, fine) = (error(16).unwrap(), error(32).unwrap());
        eprintln!("sphere: {coarse:?} at 16, {fine:?} at 32");
        assert!(fine.chamfer < 0.5 * coarse.chamfer && fine.forward > 0.0 && fine.backward > 0.0);
        let h = 2.6 / 31.0f64;
        assert!(fine.chamfer < h * h, "{fine:?} against h^2 = {}", h * h);
    }

    #[test]
    fn sharp_edges_project_onto_the_faces() {
        let cube = Cuboid::new(Vec3::zeros(), Vec3::repeat(0.5));
        let surface = ReferenceSurface::new(&cube, Aabb::new(Vec3::repeat(-0.8), Vec3::repeat(0.8)), 16).unwrap();
        let points = surface.sample(2000, 1).unwrap();
        assert!(points.iter().all(|&p| cube.distance(p).abs() < 1e-6 && (p.amax() - 0.5).abs() < 1e-6));
    }
}
