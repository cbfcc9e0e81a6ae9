use super::grid::{Grid, MAX_LIST};
use super::shape::LANES;
use super::{Bvh, Shape};
use crate::kernel::{CHUNK, Kernel};
use crate::{Aabb, Error, Points, Result, Sdf, Vec3};

/// RGB colour, each channel in `[0, 1]`.
pub type Rgb = [f32; 3];

/// Many coloured shapes, their union as one field, queried through a BVH so a distance query
/// visits only the shapes whose pruning boxes could hold the nearest surface.
///
/// Over the bounded shapes' box, a grid built from the BVH (`grid.rs`) lists per cell the shapes
/// that can be nearest somewhere in it, so a query there evaluates a short list without walking
/// the tree, and the batch path evaluates neighbouring points' lists as vectorised packets.
///
/// Unbounded shapes (planes) sit outside the tree and are evaluated on every query.
/// [`Scene::distance_brute`] and [`BruteForce`] give the same field by visiting every shape,
/// for checks and benchmarks; the BVH result equals it exactly (same f32 values, same minimum).
#[derive(Clone, Debug)]
pub struct Scene {
    shapes: Vec<Shape>,
    colors: Vec<Rgb>,
    unbounded: Vec<u32>,
    bvh: Bvh,
    /// Candidate lists per cell over the bounded shapes, so most queries skip the tree walk.
    pub(crate) grid: Option<Grid>,
    bounds: Aabb,
    lipschitz: f32,
    /// Largest per-axis spread of a packet of points that is traversed as one: [`PACKET_SPREAD`]
    /// of the bounded shapes' box diagonal.
    packet_spread: f32,
}

/// Share of the scene's size below which a packet's points count as coherent. A heuristic: at
/// 0.02 apart in a scene of size 3 the packet path ran about 2x faster per point than single
/// queries, while random points in packets ran about 6x slower (`benches/scene_query.rs`).
const PACKET_SPREAD: f32 = 1.0 / 32.0;

/// Share of the bounded shapes' extent the grid reaches beyond their bounds.
const GRID_PAD: f32 = 1.0 / 256.0;

impl Scene {
    /// A scene from shapes and their colours; errors on an empty list or a colour channel
    /// outside `[0, 1]`.
    pub fn new(items: Vec<(Shape, Rgb)>) -> Result<Self> {
        if items.is_empty() {
            return Err(Error::EmptyScene);
        }
        for (_, c) in &items {
            if let Some(&v) = c.iter().find(|v| !(0.0..=1.0).contains(*v)) {
                return Err(Error::InvalidParameter { name: "color", requirement: "in [0, 1]", value: v });
            }
        }
        let (shapes, colors): (Vec<Shape>, Vec<Rgb>) = items.into_iter().unzip();
        let (bounded, unbounded): (Vec<u32>, Vec<u32>) =
            (0..shapes.len() as u32).partition(|&i| shapes[i as usize].prune_bounds().is_finite());
        let bvh = Bvh::build(&shapes, &bounded);
        let bounds = shapes.iter().fold(Aabb::empty(), |b, s| b.union(&s.bounds()));
        let lipschitz = shapes.iter().map(|s| s.lipschitz()).fold(0.0, f32::max);
        let finite = bounded.iter().fold(Aabb::empty(), |b, &i| b.union(&shapes[i as usize].bounds()));
        let packet_spread = if finite.is_empty() { 0.0 } else { PACKET_SPREAD * (finite.max - finite.min).norm() };
        let mut scene = Self { shapes, colors, unbounded, bvh, grid: None, bounds, lipschitz, packet_spread };
        // The grid covers the bounded shapes' bounds (where a tracer clipped to the scene's bounds samples), a
        // little padded so points a rounding error outside still find a cell.
        let region = finite.padded(GRID_PAD * (finite.max - finite.min).max());
        scene.grid = Grid::build(&scene.bvh, region, |p| scene.nearest_bvh(p).0, lipschitz, scene.bvh.magnitude());
        Ok(scene)
    }

    /// Number of shapes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// Always false: a scene holds at least one shape.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// The shapes, in the order given.
    pub fn shapes(&self) -> &[Shape] {
        &self.shapes
    }

    /// Colour of shape `index` (panics if out of range).
    pub fn color(&self, index: usize) -> Rgb {
        self.colors[index]
    }

    /// BVH statistics `(nodes, depth)`, for reports.
    pub fn bvh_stats(&self) -> (usize, usize) {
        (self.bvh.node_count(), self.bvh.depth())
    }

    /// Grid statistics `(cells, cells whose queries walk the BVH)`, for reports; `(0, 0)` without a grid.
    pub fn grid_stats(&self) -> (usize, usize) {
        self.grid.as_ref().map_or((0, 0), Grid::stats)
    }

    /// Distance to the nearest shape and that shape's index, through the BVH.
    ///
    /// The distance is exactly [`Scene::distance_brute`]; on a tie the index may differ from
    /// brute force's but names a shape with that same distance. A point with a NaN coordinate
    /// gives `(NaN, 0)`.
    #[inline(always)]
    pub fn nearest(&self, p: Vec3) -> (f32, usize) {
        if let Some(list) = self.grid.as_ref().and_then(|g| g.candidates(p)) {
            let (best, index) = self.nearest_unbounded(p);
            let (shapes, order) = self.bvh.shapes();
            let (d, i) = Grid::fold(list, shapes, order, p, best, index);
            return (d, i as usize);
        }
        self.nearest_bvh(p)
    }

    /// The nearest unbounded shape (planes, which sit outside the tree): `(INFINITY, 0)` when there are none.
    #[inline(always)]
    fn nearest_unbounded(&self, p: Vec3) -> (f32, u32) {
        let (mut best, mut index) = (f32::INFINITY, 0u32);
        for &i in &self.unbounded {
            let d = self.shapes[i as usize].eval(p.x, p.y, p.z);
            if d < best {
                best = d;
                index = i;
            }
        }
        (best, index)
    }

    /// [`Scene::nearest`] by walking the tree, without the grid.
    #[inline(always)]
    fn nearest_bvh(&self, p: Vec3) -> (f32, usize) {
        if p.x.is_nan() || p.y.is_nan() || p.z.is_nan() {
            return (f32::NAN, 0);
        }
        let (best, index) = self.nearest_unbounded(p);
        let (d, i) = self.bvh.nearest(p, best, index);
        (d, i as usize)
    }

    /// How many shapes a query at `p` evaluates (unbounded ones included; the cell's list inside
    /// the grid, the BVH walk's leaves elsewhere): the cost that should grow slowly with the scene
    /// size.
    pub fn query_cost(&self, p: Vec3) -> usize {
        if p.x.is_nan() || p.y.is_nan() || p.z.is_nan() {
            return 0;
        }
        let mut evals = self.unbounded.len();
        if let Some(list) = self.grid.as_ref().and_then(|g| g.candidates(p)) {
            return evals + list.len();
        }
        let best =
            self.unbounded.iter().map(|&i| self.shapes[i as usize].eval(p.x, p.y, p.z)).fold(f32::INFINITY, f32::min);
        self.bvh.traverse::<true>(p, best, 0, &mut evals);
        evals
    }

    /// Distance to the nearest shape and its index, visiting every shape (the first on a tie).
    pub fn nearest_brute(&self, p: Vec3) -> (f32, usize) {
        if p.x.is_nan() || p.y.is_nan() || p.z.is_nan() {
            return (f32::NAN, 0);
        }
        let (mut best, mut index) = (f32::INFINITY, 0usize);
        for (i, s) in self.shapes.iter().enumerate() {
            let d = s.eval(p.x, p.y, p.z);
            if d < best {
                best = d;
                index = i;
            }
        }
        (best, index)
    }

    /// The union's distance by visiting every shape.
    pub fn distance_brute(&self, p: Vec3) -> f32 {
        self.nearest_brute(p).0
    }

    /// This scene as a field that evaluates every shape (no BVH), for benchmarks and checks.
    pub fn brute_force(&self) -> BruteForce<'_> {
        BruteForce { scene: self }
    }
}

/// BVH queries for packets of [`LANES`] consecutive points that lie close together (other
/// packets, those holding NaN, and the remainder go one point at a time), compiled for each SIMD
/// level so the lane loops vectorise.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2+fma"))]
fn scene_batch(scene: &Scene, x: &[f32], y: &[f32], z: &[f32], out: &mut [f32]) {
    let n = out.len();
    let (x, y, z) = (&x[..n], &y[..n], &z[..n]);
    let packets = n / LANES;
    for k in 0..packets {
        let r = k * LANES..(k + 1) * LANES;
        let px: &[f32; LANES] = x[r.clone()].try_into().unwrap();
        let py: &[f32; LANES] = y[r.clone()].try_into().unwrap();
        let pz: &[f32; LANES] = z[r.clone()].try_into().unwrap();
        // A packet pays off only when its points are close together (their traversals then visit
        // nearly the same nodes); spread-out or NaN packets go one point at a time.
        let spread = |v: &[f32; LANES]| {
            v.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b)) - v.iter().fold(f32::INFINITY, |a, &b| a.min(b))
        };
        if let Some(grid) = &scene.grid
            && grid_packet(scene, grid, px, py, pz, (&mut out[r.clone()]).try_into().unwrap())
        {
            continue;
        }
        let has_nan = px.iter().chain(py).chain(pz).any(|v| v.is_nan());
        let coherent = !has_nan && spread(px).max(spread(py)).max(spread(pz)) <= scene.packet_spread;
        if !coherent {
            for i in r {
                out[i] = scene.nearest(Vec3::new(x[i], y[i], z[i])).0;
            }
            continue;
        }
        let mut best = [f32::INFINITY; LANES];
        for &u in &scene.unbounded {
            let mut d = [0.0f32; LANES];
            scene.shapes[u as usize].eval_lanes(px, py, pz, &mut d);
            for l in 0..LANES {
                if d[l] < best[l] {
                    best[l] = d[l];
                }
            }
        }
        scene.bvh.nearest_packet(px, py, pz, &mut best);
        out[r].copy_from_slice(&best);
    }
    for i in packets * LANES..n {
        out[i] = scene.nearest(Vec3::new(x[i], y[i], z[i])).0;
    }
}

/// Distances at a packet of points through the grid, if every point is in a cell with a list: the union of the
/// lanes' lists (neighbouring rays' points lie in a few neighbouring cells, whose lists mostly agree) is
/// evaluated for all lanes, one vectorised loop per shape. The minimum over the union is still each lane's exact
/// minimum, since every lane's own list is in it. Returns false, writing nothing, when some point has no list.
#[inline(always)]
fn grid_packet(
    scene: &Scene,
    grid: &Grid,
    x: &[f32; LANES],
    y: &[f32; LANES],
    z: &[f32; LANES],
    out: &mut [f32; LANES],
) -> bool {
    let mut lists: [&[u32]; LANES] = [&[]; LANES];
    let mut distinct = 0;
    for l in 0..LANES {
        let Some(list) = grid.candidates(Vec3::new(x[l], y[l], z[l])) else { return false };
        if !lists[..distinct].iter().any(|&seen| std::ptr::eq(seen, list)) {
            lists[distinct] = list;
            distinct += 1;
        }
    }
    let mut union = [0u32; LANES * MAX_LIST];
    let listed: &[u32] = if distinct == 1 {
        lists[0]
    } else {
        // Merge the sorted lists, dropping repeats: take the smallest head each time.
        let mut heads = [0usize; LANES];
        let mut n = 0;
        loop {
            let mut next = u32::MAX;
            for (list, &h) in lists[..distinct].iter().zip(&heads) {
                if h < list.len() {
                    next = next.min(list[h]);
                }
            }
            if next == u32::MAX {
                break;
            }
            for (list, h) in lists[..distinct].iter().zip(&mut heads) {
                if *h < list.len() && list[*h] == next {
                    *h += 1;
                }
            }
            union[n] = next;
            n += 1;
        }
        &union[..n]
    };
    let (shapes, _) = scene.bvh.shapes();
    let mut best = [f32::INFINITY; LANES];
    let mut d = [0.0f32; LANES];
    let unbounded = scene.unbounded.iter().map(|&u| &scene.shapes[u as usize]);
    for shape in unbounded.chain(listed.iter().map(|&i| &shapes[i as usize])) {
        shape.eval_lanes(x, y, z, &mut d);
        for l in 0..LANES {
            // `<` as in the scalar path, so the same value wins.
            if d[l] < best[l] {
                best[l] = d[l];
            }
        }
    }
    *out = best;
    true
}

impl Sdf for Scene {
    fn distance(&self, p: Vec3) -> f32 {
        self.nearest(p).0
    }

    /// The nearest shape's gradient (the gradient of a minimum is that of its active term).
    fn gradient(&self, p: Vec3) -> Vec3 {
        let (_, i) = self.nearest(p);
        self.shapes[i].gradient(p)
    }

    fn bounds(&self) -> Aabb {
        self.bounds
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.shapes.iter().fold(Aabb::empty(), |b, s| b.union(&s.sublevel_bounds(level)))
    }

    fn lipschitz(&self) -> f32 {
        self.lipschitz
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
        scene_batch(self, p.x, p.y, p.z, out);
    }
}

/// A [`Scene`] evaluated by visiting every shape: the baseline the BVH is measured against.
/// Its batch path runs each shape's vectorised kernel over a chunk of points, then takes the
/// minimum, so it is a fair (SIMD) baseline.
#[derive(Clone, Copy, Debug)]
pub struct BruteForce<'a> {
    scene: &'a Scene,
}

impl Sdf for BruteForce<'_> {
    fn distance(&self, p: Vec3) -> f32 {
        self.scene.distance_brute(p)
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        let (_, i) = self.scene.nearest_brute(p);
        self.scene.shapes[i].gradient(p)
    }

    fn bounds(&self) -> Aabb {
        self.scene.bounds
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.scene.sublevel_bounds(level)
    }

    fn lipschitz(&self) -> f32 {
        self.scene.lipschitz
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        assert_eq!(p.len(), out.len(), "distance_batch: output length differs from the batch");
        let mut tmp = [0.0f32; CHUNK];
        for (c, o) in out.chunks_mut(CHUNK).enumerate() {
            let (start, m) = (c * CHUNK, o.len());
            let (x, y, z) = (&p.x[start..start + m], &p.y[start..start + m], &p.z[start..start + m]);
            o.fill(f32::INFINITY);
            for s in &self.scene.shapes {
                s.eval_slices(x, y, z, &mut tmp[..m]);
                for j in 0..m {
                    // `<`, as in the scalar path, so the same value wins.
                    if tmp[j] < o[j] {
                        o[j] = tmp[j];
                    }
                }
            }
            for j in 0..m {
                if x[j].is_nan() || y[j].is_nan() || z[j].is_nan() {
                    o[j] = f32::NAN;
                }
            }
        }
    }

    /// The nearest shape of each point found with the same vectorised sweep as [`BruteForce::distance_batch`]
    /// (first index on a tie, as [`Scene::nearest_brute`]), then its normal: what the scalar default computes,
    /// without the scalar pass over every shape per point, so normals cost brute force what its distances do.
    fn normal_batch(&self, p: Points<'_>, out: &mut [Vec3]) {
        assert_eq!(p.len(), out.len(), "normal_batch: output length differs from the batch");
        let (mut tmp, mut best, mut nearest) = ([0.0f32; CHUNK], [0.0f32; CHUNK], [0u32; CHUNK]);
        for (c, o) in out.chunks_mut(CHUNK).enumerate() {
            let (start, m) = (c * CHUNK, o.len());
            let (x, y, z) = (&p.x[start..start + m], &p.y[start..start + m], &p.z[start..start + m]);
            best[..m].fill(f32::INFINITY);
            nearest[..m].fill(0);
            for (k, s) in self.scene.shapes.iter().enumerate() {
                s.eval_slices(x, y, z, &mut tmp[..m]);
                for j in 0..m {
                    if tmp[j] < best[j] {
                        best[j] = tmp[j];
                        nearest[j] = k as u32;
                    }
                }
            }
            for j in 0..m {
                // A point with a NaN coordinate keeps shape 0, as `nearest_brute` gives it.
                let g = self.scene.shapes[nearest[j] as usize].gradient(p.get(start + j));
                let n = g.norm();
                o[j] = if n > 0.0 && n.is_finite() { g / n } else { Vec3::zeros() };
            }
        }
    }
}

#[cfg(test)]
mod brute_tests {
    use super::*;

    /// The vectorised brute-force normals equal the scalar default's (`normal` per point), bit for bit.
    #[test]
    fn brute_force_normal_batch_equals_scalar_normals() {
        use rand::{Rng, SeedableRng};
        let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(2);
        let s = Scene::random_mixed(200, 4, 1.5).unwrap();
        let b = s.brute_force();
        let mut pts: Vec<Vec3> =
            (0..600).map(|_| Vec3::new(r.random(), r.random(), r.random()) * 3.4 - Vec3::repeat(1.7)).collect();
        pts.push(Vec3::new(f32::NAN, 0.0, 0.0));
        let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (pts.iter().map(|p| p.x).collect(), pts.iter().map(|p| p.y).collect(), pts.iter().map(|p| p.z).collect());
        let mut out = vec![Vec3::zeros(); pts.len()];
        b.normal_batch(Points::new(&x, &y, &z), &mut out);
        for (p, n) in pts.iter().zip(&out) {
            let want = b.normal(*p);
            assert!(n.iter().zip(want.iter()).all(|(a, w)| a.to_bits() == w.to_bits()), "{n:?} != {want:?} at {p:?}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bvh_invariants_hold() {
        for (n, seed) in [(1, 1), (2, 2), (9, 3), (100, 4), (2000, 5)] {
            let s = Scene::random_mixed(n, seed, 1.5).unwrap();
            s.bvh.check();
            assert_eq!(s.bvh.leaves().count(), n);
            let mut seen: Vec<u32> = s.bvh.leaves().map(|(_, i)| i).collect();
            seen.sort_unstable();
            assert!(seen.iter().enumerate().all(|(k, &i)| k as u32 == i), "each shape in exactly one leaf");
            for (shape, i) in s.bvh.leaves() {
                assert_eq!(*shape, s.shapes[i as usize]);
            }
        }
    }

    /// The tree walk alone (the grid answers most queries, so the property tests mostly exercise it instead).
    #[test]
    fn bvh_walk_equals_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut r = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        for (n, seed) in [(1, 1), (30, 2), (500, 3)] {
            let s = Scene::random_mixed(n, seed, 1.5).unwrap();
            for _ in 0..2000 {
                let p = Vec3::new(r.random(), r.random(), r.random()) * 4.0 - Vec3::repeat(2.0);
                assert_eq!(s.nearest_bvh(p).0.to_bits(), s.distance_brute(p).to_bits(), "at {p:?}");
            }
        }
    }

    #[test]
    fn coincident_shapes_still_build_a_shallow_tree() {
        // 1000 identical spheres: no SAH split separates them, so the build halves by count.
        let one = (Shape::new(crate::primitives::Sphere::new(Vec3::zeros(), 1.0)), [1.0, 1.0, 1.0]);
        let s = Scene::new(vec![one; 1000]).unwrap();
        s.bvh.check();
        let (_, depth) = s.bvh_stats();
        assert!(depth <= 12, "depth {depth}");
        assert_eq!(s.nearest(Vec3::new(3.0, 0.0, 0.0)).0, 2.0);
    }
}
