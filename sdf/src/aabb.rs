use crate::Vec3;

/// An axis-aligned box `[min, max]`. An empty box has `min > max` on some axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lowest corner.
    pub min: Vec3,
    /// Highest corner.
    pub max: Vec3,
}

impl Aabb {
    /// The box from two corners (taken as given: `min` must not exceed `max`).
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// A box that contains everything; the bound of fields with no finite extent (a plane).
    pub fn infinite() -> Self {
        Self::new(Vec3::repeat(f32::NEG_INFINITY), Vec3::repeat(f32::INFINITY))
    }

    /// The box that contains nothing; the identity of [`Aabb::union`].
    pub fn empty() -> Self {
        Self::new(Vec3::repeat(f32::INFINITY), Vec3::repeat(f32::NEG_INFINITY))
    }

    /// The box `center ± half` (half extents may be zero or infinite, not negative).
    pub fn around(center: Vec3, half: Vec3) -> Self {
        Self::new(center - half, center + half)
    }

    /// Smallest box holding every point of `points` (empty for none).
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::empty(), |b, p| Aabb::new(b.min.inf(&p), b.max.sup(&p)))
    }

    /// Smallest box holding both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb::new(self.min.inf(&other.min), self.max.sup(&other.max))
    }

    /// Largest box inside both (may be empty).
    pub fn intersection(&self, other: &Aabb) -> Aabb {
        Aabb::new(self.min.sup(&other.min), self.max.inf(&other.max))
    }

    /// The box grown by `margin` on every side.
    pub fn padded(&self, margin: f32) -> Aabb {
        Aabb::new(self.min.add_scalar(-margin), self.max.add_scalar(margin))
    }

    /// True when no point lies inside.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|i| self.min[i] > self.max[i])
    }

    /// True when every side is finite.
    pub fn is_finite(&self) -> bool {
        self.min.iter().chain(self.max.iter()).all(|v| v.is_finite())
    }

    /// Centre point.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Euclidean distance from `p` to the box (0 inside): a lower bound on the distance to
    /// anything the box holds, which is what BVH pruning needs.
    pub fn distance(&self, p: Vec3) -> f32 {
        let d = (self.min - p).sup(&(p - self.max)).sup(&Vec3::zeros());
        d.norm()
    }

    /// Exact signed distance from `p` to the solid box: Euclidean outside, minus the depth below
    /// the nearest face inside. Any solid the box holds has a signed distance at least this large
    /// everywhere (outside it is farther; inside it is no deeper), so it is the lower bound BVH
    /// pruning needs for negative distances too. Infinite sides are fine: a box infinite on every
    /// axis gives `-inf`.
    #[inline]
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        let qx = (self.min.x - p.x).max(p.x - self.max.x);
        let qy = (self.min.y - p.y).max(p.y - self.max.y);
        let qz = (self.min.z - p.z).max(p.z - self.max.z);
        let (ox, oy, oz) = (qx.max(0.0), qy.max(0.0), qz.max(0.0));
        (ox * ox + oy * oy + oz * oz).sqrt() + qx.max(qy).max(qz).min(0.0)
    }

    /// The 8 corners (meaningful for finite boxes).
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 1 == 0 { a.x } else { b.x },
                if i & 2 == 0 { a.y } else { b.y },
                if i & 4 == 0 { a.z } else { b.z },
            )
        })
    }

    /// Surface area (0 for an empty box), the cost measure of the SAH BVH build.
    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.max - self.min;
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Whether `p` lies in the box (its faces included); never for NaN coordinates.
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// The parameter interval `[t_enter, t_exit]` where the ray `o + t d` is inside the box
    /// (slab method), or `None` when it misses (always for an empty box). `inv_d` is `1 / d` per component.
    pub fn ray_interval(&self, o: Vec3, inv_d: Vec3) -> Option<(f32, f32)> {
        if self.is_empty() {
            // The slabs of min = +inf, max = -inf would give (-inf, inf): a hit.
            return None;
        }
        let mut t0 = f32::NEG_INFINITY;
        let mut t1 = f32::INFINITY;
        for i in 0..3 {
            let a = (self.min[i] - o[i]) * inv_d[i];
            let b = (self.max[i] - o[i]) * inv_d[i];
            // NaN (0 * inf when the ray lies in a slab plane) is ignored by min/max.
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
        (t0 <= t1).then_some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rays_meet_boxes_and_never_the_empty_box() {
        let b = Aabb::new(Vec3::repeat(-1.0), Vec3::repeat(1.0));
        let (o, d) = (Vec3::new(-3.0, 0.5, 0.0), Vec3::x());
        let inv = d.map(|v| 1.0 / v);
        assert_eq!(b.ray_interval(o, inv), Some((2.0, 4.0)));
        assert_eq!(Aabb::empty().ray_interval(o, inv), None);
        assert!(b.contains(Vec3::new(1.0, -1.0, 0.0)) && !b.contains(Vec3::new(1.0, f32::NAN, 0.0)));
        assert!(!Aabb::empty().contains(Vec3::zeros()));
    }
}
