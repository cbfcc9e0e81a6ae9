use crate::error::{finite, non_negative, positive};
use crate::kernel::{Kernel, hypot2, kernel_batch, len2, unit_or};
use crate::{Aabb, Error, Mat3, Points, Result, Sdf, Vec3};

/// A capped cone (a frustum) around the z axis: radius `bottom_radius` at `z = -half_height`,
/// `top_radius` at `z = +half_height` about `center`; one radius may be 0 for a pointed cone.
/// Exact: in the `(rho, z)` half-plane it is a trapezoid, and the distance is the 2D distance to
/// its three outer edges.
///
/// The capped form is the one offered because it has finite bounds: an infinite cone would make
/// every scene holding it unbounded, so no ray could skip it and no BVH node could prune it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CappedCone {
    /// Centre (middle of the axis).
    pub center: Vec3,
    /// Half the length along z (> 0).
    pub half_height: f32,
    /// Radius at the bottom cap (>= 0).
    pub bottom_radius: f32,
    /// Radius at the top cap (>= 0).
    pub top_radius: f32,
}

/// The three outer edges of the trapezoid, as (start, end, outward normal) in `(rho, z)`.
struct Edges {
    e: [([f32; 2], [f32; 2], [f32; 2]); 3],
}

impl CappedCone {
    /// A cone; panics on bad parameters (see [`CappedCone::try_new`]).
    pub fn new(center: Vec3, half_height: f32, bottom_radius: f32, top_radius: f32) -> Self {
        Self::try_new(center, half_height, bottom_radius, top_radius).unwrap_or_else(|e| panic!("CappedCone::new: {e}"))
    }

    /// A cone, or an error naming the bad parameter (both radii 0 is a line, rejected).
    pub fn try_new(center: Vec3, half_height: f32, bottom_radius: f32, top_radius: f32) -> Result<Self> {
        let c = Self {
            center: finite("center", center)?,
            half_height: positive("half_height", half_height)?,
            bottom_radius: non_negative("bottom_radius", bottom_radius)?,
            top_radius: non_negative("top_radius", top_radius)?,
        };
        if c.bottom_radius.max(c.top_radius) == 0.0 {
            return Err(Error::InvalidParameter {
                name: "bottom_radius",
                requirement: "> 0 when top_radius is 0",
                value: 0.0,
            });
        }
        Ok(c)
    }

    fn edges(&self) -> Edges {
        let (h, r1, r2) = (self.half_height, self.bottom_radius, self.top_radius);
        // Side normal: the side direction (r2 - r1, 2h) turned clockwise, normalised.
        let l = len2(2.0 * h, r2 - r1);
        let side_n = [2.0 * h / l, (r1 - r2) / l];
        Edges { e: [([0.0, -h], [r1, -h], [0.0, -1.0]), ([r1, -h], [r2, h], side_n), ([r2, h], [0.0, h], [0.0, 1.0])] }
    }

    /// Nearest point of one edge to `(r, z)` and its squared distance.
    #[inline(always)]
    fn seg(a: [f32; 2], b: [f32; 2], r: f32, z: f32) -> (f32, f32, f32) {
        let (ex, ez) = (b[0] - a[0], b[1] - a[1]);
        let ee = ex * ex + ez * ez;
        let t = ((r - a[0]) * ex + (z - a[1]) * ez) / ee;
        let t = t.clamp(0.0, 1.0);
        let t = if ee > 0.0 { t } else { 0.0 };
        let (nx, nz) = (a[0] + t * ex, a[1] + t * ez);
        let (dx, dz) = (r - nx, z - nz);
        (nx, nz, dx * dx + dz * dz)
    }

    /// True when `(r, z)` is inside the trapezoid (on the axis side of the slanted edge, between the caps).
    #[inline(always)]
    fn inside(&self, r: f32, z: f32) -> bool {
        let (h, r1, r2) = (self.half_height, self.bottom_radius, self.top_radius);
        // (q - (r1, -h)) . (2h, r1 - r2) <= 0 on the axis side.
        let side = (r - r1) * (2.0 * h) + (z + h) * (r1 - r2);
        z.abs() <= h && side <= 0.0
    }

    /// Exact box after the rotation `m`: the union of the two rotated cap discs' boxes.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        let n: Vec3 = m.column(2).into();
        let c = m * self.center;
        let disc = |center: Vec3, r: f32| Aabb::around(center, n.map(|ni| r * (1.0 - ni * ni).max(0.0).sqrt()));
        disc(c - n * self.half_height, self.bottom_radius).union(&disc(c + n * self.half_height, self.top_radius))
    }
}

impl Kernel for CappedCone {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (dx, dy, dz) = (x - self.center.x, y - self.center.y, z - self.center.z);
        let r = len2(dx, dy);
        let (h, r1, r2) = (self.half_height, self.bottom_radius, self.top_radius);
        let (_, _, d0) = Self::seg([0.0, -h], [r1, -h], r, dz);
        let (_, _, d1) = Self::seg([r1, -h], [r2, h], r, dz);
        let (_, _, d2) = Self::seg([r2, h], [0.0, h], r, dz);
        let d = d0.min(d1).min(d2).sqrt();
        if self.inside(r, dz) { -d } else { d }
    }
}

impl Sdf for CappedCone {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// From the nearest point of the nearest edge to `p` (negated inside), lifted from
    /// `(rho, z)` to 3D; on the surface itself, that edge's outward normal.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        let r = hypot2(d.x, d.y); // no overflow for huge coordinates
        if r.is_nan() || d.z.is_nan() {
            return Vec3::repeat(f32::NAN);
        }
        let (ux, uy) = if r > 0.0 { (d.x / r, d.y / r) } else { (1.0, 0.0) };
        let mut best = (f32::INFINITY, [0.0f32; 2], [0.0f32; 2]);
        for (a, b, n) in self.edges().e {
            let (nx, nz, dd) = Self::seg(a, b, r, d.z);
            if dd < best.0 {
                best = (dd, [r - nx, d.z - nz], n);
            }
        }
        let (_, v, n) = best;
        let s = if self.inside(r, d.z) { -1.0 } else { 1.0 };
        let g2 = match (len2(v[0], v[1]), n) {
            (l, _) if l > 0.0 => [s * v[0] / l, s * v[1] / l],
            (_, n) => n,
        };
        unit_or(Vec3::new(g2[0] * ux, g2[0] * uy, g2[1]), Vec3::z())
    }

    fn bounds(&self) -> Aabb {
        let r = self.bottom_radius.max(self.top_radius);
        Aabb::around(self.center, Vec3::new(r, r, self.half_height))
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
