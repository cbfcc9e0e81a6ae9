use crate::error::{finite, positive};
use crate::kernel::{Kernel, hypot2, kernel_batch, len2, unit_or};
use crate::{Aabb, Mat3, Points, Result, Sdf, Vec3};

/// A capped cylinder around the z axis: radius `radius`, from `z = -half_height` to
/// `+half_height` about `center`. Exact: in the `(rho, z)` half-plane it is a rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CappedCylinder {
    /// Centre (middle of the axis).
    pub center: Vec3,
    /// Radius (> 0).
    pub radius: f32,
    /// Half the length along z (> 0).
    pub half_height: f32,
}

impl CappedCylinder {
    /// A cylinder; panics on bad parameters (see [`CappedCylinder::try_new`]).
    pub fn new(center: Vec3, radius: f32, half_height: f32) -> Self {
        Self::try_new(center, radius, half_height).unwrap_or_else(|e| panic!("CappedCylinder::new: {e}"))
    }

    /// A cylinder, or an error naming the bad parameter.
    pub fn try_new(center: Vec3, radius: f32, half_height: f32) -> Result<Self> {
        Ok(Self {
            center: finite("center", center)?,
            radius: positive("radius", radius)?,
            half_height: positive("half_height", half_height)?,
        })
    }

    /// Exact box after the rotation `m`: each cap disc (axis `n = m e_z`) reaches
    /// `radius * sqrt(1 - n_i^2)` along axis i, and the caps sit at `± half_height n`.
    pub(crate) fn rotated_bounds(&self, m: &Mat3) -> Aabb {
        let n = m.column(2);
        let half =
            Vec3::from_fn(|i, _| self.half_height * n[i].abs() + self.radius * (1.0 - n[i] * n[i]).max(0.0).sqrt());
        Aabb::around(m * self.center, half)
    }
}

impl Kernel for CappedCylinder {
    #[inline(always)]
    fn eval(&self, x: f32, y: f32, z: f32) -> f32 {
        let (dx, dy, dz) = (x - self.center.x, y - self.center.y, z - self.center.z);
        let qr = len2(dx, dy) - self.radius;
        let qz = dz.abs() - self.half_height;
        let d = len2(qr.max(0.0), qz.max(0.0)) + qr.max(qz).min(0.0);
        // `max`/`min` drop NaN; pass a NaN input through (the sum is never -inf + inf: both are >= -size).
        if (qr + qz).is_nan() { f32::NAN } else { d }
    }
}

impl Sdf for CappedCylinder {
    fn distance(&self, p: Vec3) -> f32 {
        self.eval(p.x, p.y, p.z)
    }

    /// The rectangle's 2D gradient in `(rho, z)`, turned back into 3D along the radial direction.
    fn gradient(&self, p: Vec3) -> Vec3 {
        let d = p - self.center;
        let rho = hypot2(d.x, d.y); // no overflow for huge coordinates
        let (ux, uy) = if rho > 0.0 { (d.x / rho, d.y / rho) } else { (1.0, 0.0) };
        let sz = if d.z < 0.0 { -1.0 } else { 1.0 };
        let (qr, qz) = (rho - self.radius, d.z.abs() - self.half_height);
        if qr.is_nan() || qz.is_nan() {
            return Vec3::repeat(f32::NAN);
        }
        let (gr, gz) = if qr > 0.0 || qz > 0.0 {
            let (a, b) = (qr.max(0.0), qz.max(0.0));
            let l = hypot2(a, b);
            (a / l, b / l)
        } else if qr >= qz {
            (1.0, 0.0)
        } else {
            (0.0, 1.0)
        };
        unit_or(Vec3::new(gr * ux, gr * uy, gz * sz), Vec3::z())
    }

    fn bounds(&self) -> Aabb {
        Aabb::around(self.center, Vec3::new(self.radius, self.radius, self.half_height))
    }

    fn distance_batch(&self, p: Points<'_>, out: &mut [f32]) {
        kernel_batch(self, p, out);
    }
}
