//! A bounding-volume hierarchy over shapes' pruning boxes, built with the binned surface-area
//! heuristic and queried nearest-first with a fixed-size stack.

use super::Shape;
use super::shape::LANES;
use crate::kernel::Kernel;
use crate::{Aabb, Vec3};

/// Most shapes a leaf holds when the SAH does not find a cheaper split.
const LEAF_MAX: usize = 4;
/// Centroid bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Depth beyond which the build stops trusting the SAH and splits at the median, so the tree
/// depth stays below `SAH_DEPTH + log2(n)` and the query stack below can never overflow.
const SAH_DEPTH: usize = 40;
/// Query stack entries: deeper than any tree the build makes (`SAH_DEPTH` + 32 median levels
/// cover 2^32 shapes).
const STACK: usize = 80;

/// Relative slack on the pruning test, covering f32 rounding in a shape's distance and in the
/// box distance (each a few ulps of the coordinates' magnitude; this is 64 ulps). With it, a box
/// whose exact lower bound does not exceed the current best is never skipped, so the result is
/// the exact minimum of the same f32 values brute force computes.
const SLACK: f32 = 64.0 * f32::EPSILON;

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// Interior: index of the right child (the left child follows the node). Leaf: first shape.
    index: u32,
    /// Shapes in the leaf; 0 for an interior node.
    count: u32,
}

/// The hierarchy: nodes in depth-first order and the shapes reordered to match the leaves.
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    shapes: Vec<Shape>,
    /// `order[i]`: index, in the caller's list, of `shapes[i]`.
    order: Vec<u32>,
    /// `boxes[i]`: the pruning box of `shapes[i]`.
    boxes: Vec<Aabb>,
    /// Coordinate magnitude of the shapes, the scale of the pruning slack.
    magnitude: f32,
}

#[derive(Clone, Copy)]
struct Item {
    bounds: Aabb,
    centroid: Vec3,
    index: u32,
}

impl Bvh {
    /// Builds over the shapes at `indices` of `all` (all with finite pruning boxes).
    pub(crate) fn build(all: &[Shape], indices: &[u32]) -> Self {
        let mut items: Vec<Item> = indices
            .iter()
            .map(|&i| {
                let b = all[i as usize].prune_bounds();
                debug_assert!(b.is_finite());
                Item { bounds: b, centroid: b.center(), index: i }
            })
            .collect();
        let magnitude = items.iter().map(|it| all[it.index as usize].magnitude()).fold(0.0, f32::max);
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * items.len()),
            shapes: Vec::new(),
            order: Vec::new(),
            boxes: Vec::new(),
            magnitude,
        };
        if !items.is_empty() {
            bvh.build_node(all, &mut items, 0);
        }
        bvh
    }

    fn build_node(&mut self, all: &[Shape], items: &mut [Item], depth: usize) {
        let me = self.nodes.len();
        let bounds = items.iter().fold(Aabb::empty(), |b, it| b.union(&it.bounds));
        self.nodes.push(Node { bounds, index: 0, count: 0 });
        let n = items.len();
        let cbox = Aabb::from_points(items.iter().map(|it| it.centroid));
        let extent = cbox.max - cbox.min;
        if n <= 2 || (n <= LEAF_MAX && extent.max() == 0.0) {
            return self.make_leaf(me, all, items);
        }
        let mid = match (depth < SAH_DEPTH).then(|| sah_split(items, &cbox, &bounds)).flatten() {
            Some((axis, bin, cost)) => {
                if cost >= n as f32 && n <= LEAF_MAX {
                    return self.make_leaf(me, all, items);
                }
                let k = |it: &Item| bin_of(it.centroid[axis], cbox.min[axis], extent[axis]);
                partition(items, |it| k(it) <= bin)
            }
            None => 0,
        };
        let mid = if mid == 0 || mid == n {
            // No useful SAH split (coincident centroids, or too deep): halve at the median.
            let axis = extent.imax();
            items.select_nth_unstable_by(n / 2, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
            n / 2
        } else {
            mid
        };
        let (left, right) = items.split_at_mut(mid);
        self.build_node(all, left, depth + 1);
        let r = self.nodes.len() as u32;
        self.build_node(all, right, depth + 1);
        self.nodes[me].index = r;
    }

    fn make_leaf(&mut self, me: usize, all: &[Shape], items: &[Item]) {
        self.nodes[me].index = self.shapes.len() as u32;
        self.nodes[me].count = items.len() as u32;
        for it in items {
            self.shapes.push(all[it.index as usize]);
            self.order.push(it.index);
            self.boxes.push(it.bounds);
        }
    }

    /// The shapes in leaf order, and each one's index in the caller's list.
    pub(crate) fn shapes(&self) -> (&[Shape], &[u32]) {
        (&self.shapes, &self.order)
    }

    /// Number of shapes.
    pub(crate) fn shape_count(&self) -> usize {
        self.shapes.len()
    }

    /// Coordinate magnitude of the shapes (the scale of rounding errors in their distances).
    pub(crate) fn magnitude(&self) -> f32 {
        self.magnitude
    }

    /// Appends to `out` (leaf-order indices) every shape whose pruning box comes within `limit` of `region`
    /// (the gap between the boxes, 0 where they meet), unless there are more than `most`: then returns false
    /// and `out` holds an arbitrary part of them.
    pub(crate) fn shapes_near(&self, region: &Aabb, limit: f32, most: usize, out: &mut Vec<u32>) -> bool {
        let gap2 = |b: &Aabb| {
            let g = (region.min - b.max).sup(&(b.min - region.max)).sup(&Vec3::zeros());
            g.norm_squared()
        };
        let limit2 = limit * limit;
        if self.nodes.is_empty() || gap2(&self.nodes[0].bounds) > limit2 {
            return true;
        }
        let mut stack = [0u32; STACK];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp] as usize];
            if n.count > 0 {
                for i in n.index..n.index + n.count {
                    if gap2(&self.boxes[i as usize]) <= limit2 {
                        if out.len() == most {
                            return false;
                        }
                        out.push(i);
                    }
                }
                continue;
            }
            let left = stack[sp] + 1;
            for child in [left, n.index] {
                if gap2(&self.nodes[child as usize].bounds) <= limit2 {
                    stack[sp] = child;
                    sp += 1;
                }
            }
        }
        true
    }

    /// Number of nodes.
    pub(crate) fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Depth of the deepest leaf (a root leaf has depth 1).
    pub(crate) fn depth(&self) -> usize {
        fn walk(nodes: &[Node], i: usize) -> usize {
            let n = &nodes[i];
            if n.count > 0 { 1 } else { 1 + walk(nodes, i + 1).max(walk(nodes, n.index as usize)) }
        }
        if self.nodes.is_empty() { 0 } else { walk(&self.nodes, 0) }
    }

    /// Folds the shapes' distances at `p` into `(best, index)`, visiting only nodes whose box's
    /// signed distance (a lower bound on every distance inside it, negative values included)
    /// can beat `best`; the nearer child first, the farther one on the stack. Comparisons run on
    /// [`key`]s, which order like the distances and save a square root per box.
    #[inline(always)]
    pub(crate) fn nearest(&self, p: Vec3, best: f32, index: u32) -> (f32, u32) {
        self.traverse::<false>(p, best, index, &mut 0)
    }

    /// [`Bvh::nearest`] that also adds the number of shapes evaluated to `evals` (when `COUNT`;
    /// otherwise the counting compiles away).
    #[inline(always)]
    pub(crate) fn traverse<const COUNT: bool>(
        &self,
        p: Vec3,
        mut best: f32,
        mut index: u32,
        evals: &mut usize,
    ) -> (f32, u32) {
        if self.nodes.is_empty() {
            return (best, index);
        }
        let slack = SLACK * (p.x.abs() + p.y.abs() + p.z.abs() + self.magnitude);
        let mut stack = [(0u32, 0.0f32); STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        if !visit(box_key(&self.nodes[0].bounds, p), key(best + slack)) {
            return (best, index);
        }
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.index as usize;
                if COUNT {
                    *evals += n.count as usize;
                }
                for i in first..first + n.count as usize {
                    let d = self.shapes[i].eval(p.x, p.y, p.z);
                    if d < best {
                        best = d;
                        index = self.order[i];
                    }
                }
            } else {
                let (l, r) = (node + 1, n.index as usize);
                let (dl, dr) = (box_key(&self.nodes[l].bounds, p), box_key(&self.nodes[r].bounds, p));
                let ((near, dn), (far, df)) = if dl <= dr { ((l, dl), (r, dr)) } else { ((r, dr), (l, dl)) };
                let limit = key(best + slack);
                if visit(df, limit) {
                    stack[sp] = (far as u32, df);
                    sp += 1;
                }
                if visit(dn, limit) {
                    node = near;
                    continue;
                }
            }
            loop {
                if sp == 0 {
                    return (best, index);
                }
                sp -= 1;
                let (nd, d) = stack[sp];
                if visit(d, key(best + slack)) {
                    node = nd as usize;
                    break;
                }
            }
        }
    }

    /// [`Bvh::nearest`]'s distance for a packet of points at once (no NaN coordinates): a node is
    /// visited when any lane's box key can beat that lane's best, and each leaf shape is
    /// evaluated for all lanes in one vectorised loop. Every lane still gets the exact minimum
    /// (a node is skipped only when it can improve no lane). Pays off when the points are
    /// coherent, as a tile of neighbouring rays is; `best` holds the lanes' starting values.
    #[inline(always)]
    pub(crate) fn nearest_packet(&self, x: &[f32; LANES], y: &[f32; LANES], z: &[f32; LANES], best: &mut [f32; LANES]) {
        if self.nodes.is_empty() {
            return;
        }
        let mut slack = [0.0f32; LANES];
        for l in 0..LANES {
            slack[l] = SLACK * (x[l].abs() + y[l].abs() + z[l].abs() + self.magnitude);
        }
        let visit_any = |b: &Aabb, best: &[f32; LANES]| {
            let mut hit = false;
            let mut near = f32::INFINITY;
            for l in 0..LANES {
                let k = box_key(b, Vec3::new(x[l], y[l], z[l]));
                hit |= visit(k, key(best[l] + slack[l]));
                near = near.min(k);
            }
            (hit, near)
        };
        let mut stack = [0u32; STACK];
        let mut sp = 0usize;
        let mut node = 0usize;
        if !visit_any(&self.nodes[0].bounds, best).0 {
            return;
        }
        let mut d = [0.0f32; LANES];
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                let first = n.index as usize;
                for shape in &self.shapes[first..first + n.count as usize] {
                    shape.eval_lanes(x, y, z, &mut d);
                    for l in 0..LANES {
                        // `<` as in the scalar path, so the same value wins.
                        if d[l] < best[l] {
                            best[l] = d[l];
                        }
                    }
                }
            } else {
                let (l, r) = (node + 1, n.index as usize);
                let ((hl, kl), (hr, kr)) =
                    (visit_any(&self.nodes[l].bounds, best), visit_any(&self.nodes[r].bounds, best));
                let (near, far, hn, hf) = if kl <= kr { (l, r, hl, hr) } else { (r, l, hr, hl) };
                if hf {
                    stack[sp] = far as u32;
                    sp += 1;
                }
                if hn {
                    node = near;
                    continue;
                }
            }
            loop {
                if sp == 0 {
                    return;
                }
                sp -= 1;
                let nd = stack[sp] as usize;
                if visit_any(&self.nodes[nd].bounds, best).0 {
                    node = nd;
                    break;
                }
            }
        }
    }

    /// Shapes in leaf order, with their original indices (for checks).
    #[cfg(test)]
    pub(crate) fn leaves(&self) -> impl Iterator<Item = (&Shape, u32)> {
        self.shapes.iter().zip(self.order.iter().copied())
    }
}

/// `d |d|`: strictly increasing in `d`, so comparing keys is comparing signed distances, and
/// the key of a box's signed distance needs no square root.
#[inline(always)]
fn key(d: f32) -> f32 {
    d * d.abs()
}

/// Whether a box with key `k` can hold a distance below the one with key `limit`. An infinite
/// limit (no shape found yet, or squares overflowing f32 for coordinates near 1e19) visits
/// everything, so the result stays exact where the keys cannot tell boxes apart.
#[inline(always)]
fn visit(k: f32, limit: f32) -> bool {
    k < limit || limit == f32::INFINITY
}

/// `key(b.signed_distance(p))` without the square root: outside, the squared distance;
/// inside (all offsets <= 0), minus the squared depth.
#[inline(always)]
fn box_key(b: &Aabb, p: Vec3) -> f32 {
    let qx = (b.min.x - p.x).max(p.x - b.max.x);
    let qy = (b.min.y - p.y).max(p.y - b.max.y);
    let qz = (b.min.z - p.z).max(p.z - b.max.z);
    let (ox, oy, oz) = (qx.max(0.0), qy.max(0.0), qz.max(0.0));
    let o2 = ox * ox + oy * oy + oz * oz;
    let m = qx.max(qy).max(qz);
    if o2 > 0.0 { o2 } else { -(m * m) }
}

/// Bin of a centroid coordinate `c` in `[lo, lo + extent]`.
fn bin_of(c: f32, lo: f32, extent: f32) -> usize {
    if extent <= 0.0 {
        return 0;
    }
    (((c - lo) / extent * BINS as f32) as usize).min(BINS - 1)
}

/// The cheapest binned SAH split `(axis, last bin on the left, cost)` with cost in units of one
/// shape evaluation (`1 + (A_l N_l + A_r N_r) / A`), or `None` if every axis is flat.
fn sah_split(items: &[Item], cbox: &Aabb, bounds: &Aabb) -> Option<(usize, usize, f32)> {
    let area = bounds.surface_area().max(f32::MIN_POSITIVE);
    let mut best: Option<(usize, usize, f32)> = None;
    for axis in 0..3 {
        let extent = cbox.max[axis] - cbox.min[axis];
        if extent <= 0.0 {
            continue;
        }
        let mut boxes = [Aabb::empty(); BINS];
        let mut counts = [0usize; BINS];
        for it in items {
            let b = bin_of(it.centroid[axis], cbox.min[axis], extent);
            boxes[b] = boxes[b].union(&it.bounds);
            counts[b] += 1;
        }
        // Suffix areas and counts for the right side of each split.
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0usize; BINS];
        let (mut acc, mut cnt) = (Aabb::empty(), 0);
        for b in (1..BINS).rev() {
            acc = acc.union(&boxes[b]);
            cnt += counts[b];
            right_area[b] = acc.surface_area();
            right_count[b] = cnt;
        }
        let (mut acc, mut cnt) = (Aabb::empty(), 0);
        for b in 0..BINS - 1 {
            acc = acc.union(&boxes[b]);
            cnt += counts[b];
            if cnt == 0 || right_count[b + 1] == 0 {
                continue;
            }
            let cost = 1.0 + (acc.surface_area() * cnt as f32 + right_area[b + 1] * right_count[b + 1] as f32) / area;
            if best.is_none_or(|(_, _, c)| cost < c) {
                best = Some((axis, b, cost));
            }
        }
    }
    best
}

/// Reorders `items` so those satisfying `left` come first; returns how many do.
fn partition(items: &mut [Item], left: impl Fn(&Item) -> bool) -> usize {
    let mut i = 0;
    for j in 0..items.len() {
        if left(&items[j]) {
            items.swap(i, j);
            i += 1;
        }
    }
    i
}

impl Bvh {
    /// Checks the invariants (every shape's pruning box inside each ancestor box; leaves cover
    /// every shape once); used by tests.
    #[cfg(test)]
    pub(crate) fn check(&self) {
        fn walk(b: &Bvh, i: usize, parent: &Aabb, seen: &mut usize) {
            let n = &b.nodes[i];
            let inside = |x: &Aabb| (0..3).all(|k| x.min[k] >= parent.min[k] && x.max[k] <= parent.max[k]);
            assert!(inside(&n.bounds), "node box outside its parent");
            if n.count > 0 {
                for s in &b.shapes[n.index as usize..(n.index + n.count) as usize] {
                    let pb = s.prune_bounds();
                    assert!((0..3).all(|k| pb.min[k] >= n.bounds.min[k] && pb.max[k] <= n.bounds.max[k]));
                }
                *seen += n.count as usize;
            } else {
                walk(b, i + 1, &n.bounds, seen);
                walk(b, n.index as usize, &n.bounds, seen);
            }
        }
        let mut seen = 0;
        if !self.nodes.is_empty() {
            walk(self, 0, &self.nodes[0].bounds, &mut seen);
        }
        assert_eq!(seen, self.shapes.len());
    }
}
