//! A uniform grid over the bounded shapes whose cells list every shape that can be nearest somewhere in the cell,
//! so a distance query inside the grid is one cell lookup and a handful of shape evaluations, with no tree walk.
//!
//! A cell's list is built from the [`Bvh`]: if the nearest shape at the cell's centre is `d` away, no point of
//! the cell is farther than `U = d + L h` from some shape (`h` the cell's half-diagonal, `L` the largest Lipschitz
//! bound), and a shape whose pruning box is more than `max(U, 0)` from the cell can be nearest nowhere in it (its
//! distance is at least its box's). The list holds every other shape, so the minimum over it is the minimum over
//! all shapes: the same f32 value the BVH and brute force return. Cells whose lists would be long (large
//! overlapping shapes) are marked so their queries go through the BVH instead, which bounds memory and query cost.

use super::{Bvh, Shape};
use crate::kernel::Kernel;
use crate::{Aabb, Vec3};

/// Cells per bounded shape: cells well below a shape's size, so a cell's list holds little more than the shapes
/// that are really nearest in it. On the 1000-shape mixed scene (W1 camera, one thread) a frame took 54 ms at 24
/// cells per shape, 45 at 64, 39 at 128, 36 at 256 and no less at 384 or 512, while the build grew from 0.06 s
/// to 0.3-0.4 s (release).
const CELLS_PER_SHAPE: usize = 256;
/// Most cells in a grid (64^3, the per-axis limit cubed): caps memory and build time for very large scenes.
const MAX_CELLS: usize = 1 << 18;
/// Longest list a cell keeps; a cell that needs more sends its queries to the BVH.
pub(crate) const MAX_LIST: usize = 32;
/// `len` of a cell whose queries go to the BVH.
const FALLBACK: u32 = u32::MAX;
/// Share of a cell's size its box is padded by before its list is built, so a point that rounding puts in a
/// neighbouring cell (the cell index is computed in f32) still lies in the box its list was built for.
const PAD: f32 = 1.0 / 64.0;
/// Relative slack on the bound `U`, covering f32 rounding in the distances and boxes it is built from (as the
/// BVH's pruning slack does: 64 ulps of the coordinates' magnitude).
const SLACK: f32 = 256.0 * f32::EPSILON;

/// The grid: cell `(i, j, k)` is `cells[(k * dims[1] + j) * dims[0] + i]`, a range of `items` (indices of the
/// BVH's shapes, in leaf order).
#[derive(Clone, Debug)]
pub(crate) struct Grid {
    lo: Vec3,
    hi: Vec3,
    /// Cells per unit length along each axis.
    scale: Vec3,
    dims: [usize; 3],
    /// `(first item, number of items)`, or `(_, FALLBACK)`.
    cells: Vec<(u32, u32)>,
    items: Vec<u32>,
}

impl Grid {
    /// A grid over `bounds` for the BVH's shapes, or `None` when there are none or `bounds` is empty or not
    /// finite. `nearest(p)` is the scene's distance at `p` (over every shape, unbounded ones included);
    /// `lipschitz` bounds every shape's Lipschitz constant; `magnitude` is the shapes' coordinate magnitude.
    pub(crate) fn build(
        bvh: &Bvh,
        bounds: Aabb,
        nearest: impl Fn(Vec3) -> f32,
        lipschitz: f32,
        magnitude: f32,
    ) -> Option<Self> {
        if bvh.shape_count() == 0 || bounds.is_empty() || !bounds.is_finite() {
            return None;
        }
        let extent = bounds.max - bounds.min;
        let target = (CELLS_PER_SHAPE * bvh.shape_count()).clamp(1, MAX_CELLS);
        // Cubic cells of side `side` where the extent allows, one cell across a flat axis.
        let volume: f32 = extent.iter().map(|e| e.max(f32::MIN_POSITIVE)).product();
        let side = (volume / target as f32).cbrt().max(extent.max() / 64.0);
        let dims = [0, 1, 2].map(|a| ((extent[a] / side).ceil() as usize).clamp(1, 64));
        let scale = Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32)
            .component_div(&extent.map(|e| if e > 0.0 { e } else { 1.0 }));
        let cell_size = extent.component_div(&Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32));
        let slack = SLACK * (bounds.min.abs().sup(&bounds.max.abs()).sum() + magnitude);
        let mut grid = Grid { lo: bounds.min, hi: bounds.max, scale, dims, cells: Vec::new(), items: Vec::new() };
        let mut list = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let corner = bounds.min + cell_size.component_mul(&Vec3::new(i as f32, j as f32, k as f32));
                    let cell = Aabb::new(corner, corner + cell_size).padded(PAD * cell_size.max());
                    let reach = cell.center();
                    let half = 0.5 * (cell.max - cell.min).norm();
                    let upper = nearest(reach) + lipschitz * half * (1.0 + SLACK) + slack;
                    list.clear();
                    let fits = upper.is_finite() && bvh.shapes_near(&cell, upper.max(0.0) + slack, MAX_LIST, &mut list);
                    if fits {
                        list.sort_unstable();
                        grid.cells.push((grid.items.len() as u32, list.len() as u32));
                        grid.items.extend_from_slice(&list);
                    } else {
                        grid.cells.push((0, FALLBACK));
                    }
                }
            }
        }
        Some(grid)
    }

    /// The candidate list (BVH leaf-order shape indices) of the cell holding `p`; `None` outside the grid (NaN
    /// included) or where the cell sends queries to the BVH.
    #[inline(always)]
    pub(crate) fn candidates(&self, p: Vec3) -> Option<&[u32]> {
        let inside = p.x >= self.lo.x
            && p.y >= self.lo.y
            && p.z >= self.lo.z
            && p.x <= self.hi.x
            && p.y <= self.hi.y
            && p.z <= self.hi.z;
        if !inside {
            return None;
        }
        // Non-negative here, so the casts truncate towards the cell; the top face belongs to the last cell.
        let i = (((p.x - self.lo.x) * self.scale.x) as usize).min(self.dims[0] - 1);
        let j = (((p.y - self.lo.y) * self.scale.y) as usize).min(self.dims[1] - 1);
        let k = (((p.z - self.lo.z) * self.scale.z) as usize).min(self.dims[2] - 1);
        let (first, len) = self.cells[(k * self.dims[1] + j) * self.dims[0] + i];
        (len != FALLBACK).then(|| &self.items[first as usize..(first + len) as usize])
    }

    /// Folds the distances at `p` of the listed shapes (indices into `shapes`, the BVH's leaf order; `order` maps
    /// them to the caller's) into `(best, index)`.
    #[inline(always)]
    pub(crate) fn fold(
        list: &[u32],
        shapes: &[Shape],
        order: &[u32],
        p: Vec3,
        mut best: f32,
        mut index: u32,
    ) -> (f32, u32) {
        for &i in list {
            let d = shapes[i as usize].eval(p.x, p.y, p.z);
            if d < best {
                best = d;
                index = order[i as usize];
            }
        }
        (best, index)
    }

    /// Number of cells, and of those that send their queries to the BVH (for reports and tests).
    pub(crate) fn stats(&self) -> (usize, usize) {
        (self.cells.len(), self.cells.iter().filter(|c| c.1 == FALLBACK).count())
    }
}

#[cfg(test)]
mod tests {
    use crate::primitives::{Plane, Sphere};
    use crate::scene::{Scene, Shape};
    use crate::{Points, Sdf, Vec3};
    use rand::{Rng, SeedableRng};

    /// Scenes for the grid: a mixed cloud, the same with a plane (an unbounded shape outside the grid), and
    /// large overlapping spheres whose cells list more than `MAX_LIST` shapes and so fall back to the BVH.
    fn scenes() -> Vec<Scene> {
        let cloud = Scene::random_mixed(300, 11, 1.5).unwrap();
        let mut items: Vec<_> = cloud.shapes().iter().enumerate().map(|(i, s)| (*s, cloud.color(i))).collect();
        items.push((Shape::new(Plane::new(Vec3::new(0.2, 0.1, 1.0), -0.4)), [0.5; 3]));
        let with_plane = Scene::new(items).unwrap();
        let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let big = (0..100)
            .map(|_| {
                let c = Vec3::new(r.random(), r.random(), r.random()) * 0.5;
                (Shape::new(Sphere::new(c, 1.0 + r.random::<f32>())), [1.0; 3])
            })
            .collect();
        vec![cloud, with_plane, Scene::new(big).unwrap()]
    }

    /// Points where the grid is most likely to go wrong: on the planes between cells (where the f32 cell index
    /// may round to the neighbour), at cell corners, just inside and outside the grid's faces, and anywhere.
    fn awkward_points(g: &super::Grid, r: &mut impl Rng) -> Vec<Vec3> {
        let size = (g.hi - g.lo).component_div(&Vec3::new(g.dims[0] as f32, g.dims[1] as f32, g.dims[2] as f32));
        let mut pts = Vec::new();
        for _ in 0..3000 {
            let u = Vec3::new(r.random(), r.random(), r.random());
            let mut p = g.lo + (g.hi - g.lo).component_mul(&u);
            match r.random_range(0..4) {
                0 => {}
                1 => {
                    let a = r.random_range(0..3);
                    p[a] = g.lo[a] + (r.random_range(0..=g.dims[a]) as f32) * size[a];
                }
                2 => {
                    for a in 0..3 {
                        p[a] = g.lo[a] + (r.random_range(0..=g.dims[a]) as f32) * size[a];
                    }
                }
                _ => {
                    let a = r.random_range(0..3);
                    let face = if r.random() { g.lo[a] } else { g.hi[a] };
                    p[a] = face + (r.random::<f32>() - 0.5) * 1e-4;
                }
            }
            pts.push(p);
        }
        pts
    }

    #[test]
    fn grid_queries_equal_brute_force() {
        let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let mut fallbacks = 0;
        for scene in scenes() {
            let g = scene.grid.as_ref().expect("bounded shapes get a grid");
            fallbacks += g.stats().1;
            let pts = awkward_points(g, &mut r);
            for p in &pts {
                assert_eq!(scene.distance(*p).to_bits(), scene.distance_brute(*p).to_bits(), "at {p:?}");
                let (d, i) = scene.nearest(*p);
                assert_eq!(scene.shapes()[i].distance(*p).to_bits(), d.to_bits(), "index names the nearest shape");
            }
            // The batch path in packets of neighbouring points (as a tile of rays gives), which span a few cells.
            let mut batch = Vec::new();
            for p in pts.iter().take(400) {
                batch.extend((0..8).map(|k| p + Vec3::new(k as f32, (k % 3) as f32, (k % 2) as f32) * 0.01));
            }
            let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) = (
                batch.iter().map(|p| p.x).collect(),
                batch.iter().map(|p| p.y).collect(),
                batch.iter().map(|p| p.z).collect(),
            );
            let mut out = vec![0.0; batch.len()];
            scene.distance_batch(Points::new(&x, &y, &z), &mut out);
            for (p, d) in batch.iter().zip(&out) {
                assert_eq!(d.to_bits(), scene.distance_brute(*p).to_bits(), "batch at {p:?}");
            }
        }
        assert!(fallbacks > 0, "the overlapping spheres' cells must exercise the fallback to the BVH");
    }

    #[test]
    fn lists_are_short_where_shapes_are_small() {
        // The mixed cloud's shapes are about a cell across: lists of a few shapes, and no cell falls back.
        let s = Scene::random_mixed(1000, 0, 1.5).unwrap();
        let g = s.grid.as_ref().unwrap();
        let mean = g.items.len() as f64 / g.cells.len() as f64;
        assert!(mean < 12.0, "mean list length {mean}");
        assert!(g.stats().1 * 100 < g.stats().0, "fallback cells {:?}", g.stats());
    }
}
