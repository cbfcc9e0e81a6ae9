use crate::error::{finite, positive};
use crate::kernel::{Kernel, kernel_batch, unit_or};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

const INV_SQRT3: f32 = 0.577_350_26;

/// A regular octahedron `|x| + |y| + |z| <= size` about `center` (vertices at `± size` on each
/// axis). Exact: inside, the distance to the nearest face plane; outside, by symmetry the
/// distance from `|p - c|` to the face triangle of the first octant, found as the Euclidean
/// projection onto the simplex `{v >= 0, v.x + v.y + v.z = size}` (threshold `tau`, projection
/// `max(v - tau, 0)`, so the offset to it is `min(v, tau)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Octahedron {
    /// Centre.
    pub center: Vec3,
    /// Distance from the centre to each vertex (> 0).
    pub size: f32,
}

impl Octahedron {
    /// An octahedron; panics on a size that is not > 0 (see [`Octahedron::try_new`]).
    pub fn new(center: Vec3, size: f32) -> Self {
        Self::try_new(center, size).unwrap_or_else(|e| panic!("Octahedron::new: {e}"))
    }

    /// An octahedron, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, size: f32) -> Result<Self> {
        Ok(Self { center: finite("center", center)?, size: positive("size", size)? })
    }

    /// Exact box after the rotation `m`: the box of the six rotated vertices.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        let c = m * self.center;
        let half = Vec3::from_fn(|i, _| self.size * m.row(i).abs().max());
        Aabb::around(c, half)
    }

    /// Simplex-projection threshold for the first-octant point `(x, y, z)` with `x + y + z > size`.
    #[inline(always)]
    fn tau(&self, x: f32, y: f32, z: f32) -> f32 {
        let s = self.size;
        let u1 = x.max(y).max(z);
        let u3 = x.min(y).min(z);
        let u2 = x.min(y).max(x.max(y).min(z));
        let t1 = u1 - s;
        let t2 = (u1 + u2 - s) * 0.5;
        let t3 = (u1 + u2 + u3 - s) * (1.0 / 3.0);
        // The largest k with u_k > t_k picks the threshold (the k largest coordinates stay positive).
        if 2.0 * u3 > u1 + u2 - s {
            t3
        } else if u2 > u1 - s {
            t2
        } else {
            t1
        }
    }
}

impl Kernel for Octahedron {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (x, y, z) = ((x - self.center.x).abs(), (y - self.center.y).abs(), (z - self.center.z).abs());
        let sum = x + y + z;
        let tau = self.tau(x, y, z);
        let (ox, oy, oz) = (x.min(tau), y.min(tau), z.min(tau));
        let outside = (ox * ox + oy * oy + oz * oz).sqrt();
        if sum > self.size { outside } else { (sum - self.size) * INV_SQRT3 }
    }
}

impl Sdf for Octahedron {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// Outside, the unit offset from the projection; inside (and on the surface), the nearest face's normal.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        if d.iter().any(|c| c.is_nan()) {
            return Vec3::repeat(f32::NAN);
        }
        let s = d.map(|c| if c < 0.0 { -1.0 } else { 1.0 });
        let a = d.abs();
        if a.sum() > self.size {
            let tau = self.tau(a.x, a.y, a.z);
            unit_or(a.map(|c| c.min(tau)).component_mul(&s), s * INV_SQRT3)
        } else {
            s * INV_SQRT3
        }
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, Vec3::repeat(self.size))
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
