use nsr_sdf::Vec3;

/// Leaves this small are scanned rather than split further.
const LEAF: usize = 8;

/// A static 3-d tree for nearest-neighbour queries over a fixed point set.
///
/// Built by recursive median splits on the widest axis into one permuted array (no node
/// allocations); a query descends to its leaf, then visits the far side of a split only when the
/// splitting plane is nearer than the best point so far. Exact: ties aside, it returns what a
/// brute-force scan returns.
#[derive(Clone, Debug)]
pub struct KdTree {
    /// Points in tree order.
    points: Vec<Vec3>,
    /// Original index of each tree-ordered point.
    index: Vec<u32>,
    /// Split axis of the subtree whose median sits at this position.
    axis: Vec<u8>,
}

impl KdTree {
    /// A tree over `points` (indices returned by queries refer to this slice).
    pub fn new(points: &[Vec3]) -> Self {
        assert!(points.len() < u32::MAX as usize, "KdTree: too many points for 32-bit indices");
        let mut order: Vec<u32> = (0..points.len() as u32).collect();
        let mut axis = vec![0u8; points.len()];
        build(points, &mut order, &mut axis, 0);
        Self { points: order.iter().map(|&i| points[i as usize]).collect(), index: order, axis }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when the tree holds no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to `q`: its index in the slice the tree was built from and its Euclidean
    /// distance. `None` for an empty tree.
    pub fn nearest(&self, q: Vec3) -> Option<(usize, f32)> {
        if self.points.is_empty() {
            return None;
        }
        let mut best = (usize::MAX, f32::INFINITY);
        self.search(q, 0, self.points.len(), &mut best);
        Some((self.index[best.0] as usize, best.1.sqrt()))
    }

    /// Search tree positions `lo..hi`, keeping (position, squared distance) of the best.
    fn search(&self, q: Vec3, lo: usize, hi: usize, best: &mut (usize, f32)) {
        if hi - lo <= LEAF {
            for k in lo..hi {
                let d = (self.points[k] - q).norm_squared();
                if d < best.1 {
                    *best = (k, d);
                }
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let a = self.axis[mid] as usize;
        let diff = q[a] - self.points[mid][a];
        let d = (self.points[mid] - q).norm_squared();
        if d < best.1 {
            *best = (mid, d);
        }
        let (near, far) = if diff < 0.0 { ((lo, mid), (mid + 1, hi)) } else { ((mid + 1, hi), (lo, mid)) };
        self.search(q, near.0, near.1, best);
        if diff * diff < best.1 {
            self.search(q, far.0, far.1, best);
        }
    }
}

/// Arrange `order[..]` so its median (on the widest axis) sits in the middle with smaller
/// coordinates before it and larger after, recursively.
fn build(points: &[Vec3], order: &mut [u32], axis: &mut [u8], offset: usize) {
    let n = order.len();
    if n <= LEAF {
        return;
    }
    let (mut lo, mut hi) = (Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY));
    for &i in order.iter() {
        lo = lo.inf(&points[i as usize]);
        hi = hi.sup(&points[i as usize]);
    }
    let a = (hi - lo).imax();
    let mid = n / 2;
    order.select_nth_unstable_by(mid, |&i, &j| points[i as usize][a].total_cmp(&points[j as usize][a]));
    axis[offset + mid] = a as u8;
    let (left, rest) = order.split_at_mut(mid);
    build(points, left, axis, offset);
    build(points, &mut rest[1..], axis, offset + mid + 1);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn brute(points: &[Vec3], q: Vec3) -> f32 {
        points.iter().map(|p| (p - q).norm()).fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn matches_brute_force() {
        let mut rng = Pcg64::seed_from_u64(3);
        let mut cloud: Vec<Vec3> = (0..3000).map(|_| Vec3::new(rng.random(), rng.random(), rng.random())).collect();
        // Awkward inputs: exact duplicates, a flat cluster (zero extent on an axis), a far outlier.
        cloud.extend(std::iter::repeat_n(Vec3::new(0.5, 0.5, 0.5), 40));
        cloud.extend((0..200).map(|i| Vec3::new(i as f32 * 1e-3, 0.25, 0.0)));
        cloud.push(Vec3::repeat(100.0));
        let tree = KdTree::new(&cloud);
        for k in 0..2000 {
            let q = if k % 10 == 0 { cloud[k] } else { Vec3::new(rng.random(), rng.random(), rng.random()) * 1.4 };
            let (i, d) = tree.nearest(q).unwrap();
            // The tree computes the same f32 expression as the scan, so the distances are equal.
            assert_eq!(d, brute(&cloud, q), "query {q:?}");
            assert_eq!((cloud[i] - q).norm(), d);
        }
        assert!(KdTree::new(&[]).nearest(Vec3::zeros()).is_none());
        assert_eq!(KdTree::new(&[Vec3::x()]).nearest(Vec3::zeros()), Some((0, 1.0)));
    }
}
