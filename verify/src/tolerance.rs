//! Per-pixel tolerances, derived from the bounds that come with each reference rather than one blanket epsilon.
//!
//! Every reference is a surface displaced from the analytic one by at most `delta_ref` along the normal (the
//! mesh's tessellation error, plus Mitsuba's float32 intersection error expressed as such a displacement), and
//! our tracer stops within `eps_ours = eps + 8 u (|o| + t)` of the analytic surface (its `eps`, plus float32
//! rounding of `o + t d` and of the field; u = 2^-24). Two surfaces `D = delta_ref + eps_ours` apart meet a ray
//! of incidence cosine `c` at distances that differ by `D / c` to first order. Exactly, for a locally spherical
//! surface of radius `rho`, the difference is `rho c (1 - sqrt(1 - 2 D / (rho c^2)))`, and `1 - sqrt(1 - x) <= x`
//! for `x <= 1` gives `<= 2 D / c` whenever `rho c^2 / 2 >= D`. `rho c^2 / 2` is how deep the ray dips into the
//! surface (or how far it passes it): the generator's per-pixel `margin`. So every ray with `margin > D` obeys
//! `|t - t_ref| <= 2 D / c` (+ float32 storage of t), and its hit or miss cannot differ between the two surfaces
//! (a surface moved by less than the margin cannot gain or lose a tangency). Rays with `margin <= D` are the
//! near-silhouette rays, where hit masks may legitimately differ: they are counted, not compared.
//!
//! Normals: the reference normal is within `delta_normal` of the analytic normal at the nearest surface point,
//! and that point is within `|t - t_ref| + delta_ref` of our hit; the normal turns by at most `kappa` (largest
//! principal curvature) per unit length, so the angle is within `delta_normal + kappa (tol_t + delta_ref)`
//! (+ float32 normalisation). At sharp edges the normal is undefined: pixels whose exact hit lies within the
//! band (over `c`) of an edge are counted with the near-silhouette ones.

use crate::fixture::Note;

/// float32 unit roundoff.
pub const U: f64 = 1.0 / (1u64 << 24) as f64;

/// The bounds of one view's references and of our tracer's settings.
#[derive(Clone, Copy, Debug)]
pub struct Bounds {
    /// Tessellation error: the mesh is within this of the analytic surface.
    pub delta_mesh: f64,
    /// Interpolated-normal error of the mesh (radians).
    pub delta_normal: f64,
    /// Largest principal curvature of the scene's surfaces.
    pub curvature: f64,
    /// Mitsuba's float32 intersection error, in ulps of `|o| + t` over `|cos|`.
    pub mitsuba_ulps: f64,
    /// Our tracer's hit threshold.
    pub eps: f64,
}

/// Which kind of reference a comparison is against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reference {
    /// The closed-form answer (float64, stored as float32).
    Exact,
    /// trimesh + embree on the mesh (float64-refined hits, stored as float32).
    Trimesh,
    /// Mitsuba `ray_intersect` on our rays (float32).
    Mitsuba,
    /// Mitsuba's own camera and AOVs (float32 rays built by Mitsuba, so twice the float32 allowance).
    MitsubaCamera,
}

impl Reference {
    /// Name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Reference::Exact => "closed form",
            Reference::Trimesh => "trimesh+embree",
            Reference::Mitsuba => "mitsuba ray_intersect",
            Reference::MitsubaCamera => "mitsuba sensor AOV",
        }
    }
}

impl Bounds {
    /// The bounds stated in a fixture's note, for a tracer with hit threshold `eps`.
    pub fn from_note(note: &Note, eps: f32) -> Self {
        Self {
            delta_mesh: note.delta_mesh,
            delta_normal: note.delta_normal_rad,
            curvature: note.curvature_max,
            mitsuba_ulps: note.mitsuba_ulps,
            eps: eps as f64,
        }
    }

    /// How far our hit may lie from the analytic surface, along the normal, for coordinates of size `scale`.
    pub fn ours(&self, scale: f64) -> f64 {
        self.eps + 8.0 * U * scale
    }

    /// How far the reference's surface may lie from the analytic one (a displacement along the normal).
    pub fn reference(&self, r: Reference, scale: f64) -> f64 {
        match r {
            Reference::Exact => 0.0,
            Reference::Trimesh => self.delta_mesh,
            Reference::Mitsuba => self.delta_mesh + self.mitsuba_ulps * U * scale,
            Reference::MitsubaCamera => self.delta_mesh + 2.0 * self.mitsuba_ulps * U * scale,
        }
    }

    /// The near-silhouette band `D`: rays with `margin <= D` may hit one surface and miss the other.
    pub fn band(&self, r: Reference, scale: f64) -> f64 {
        self.reference(r, scale) + self.ours(scale)
    }

    /// Hit-distance tolerance `2 D / c`, plus float32 rounding of both stored distances.
    pub fn t_tol(&self, r: Reference, scale: f64, cos: f64, t: f64) -> f64 {
        2.0 * self.band(r, scale) / cos.max(1e-9) + 2.0 * U * t
    }

    /// Normal-angle tolerance for a pixel whose hit-distance tolerance is `t_tol`.
    pub fn angle_tol(&self, r: Reference, scale: f64, t_tol: f64) -> f64 {
        let mesh_normal = if r == Reference::Exact { 0.0 } else { self.delta_normal };
        mesh_normal + self.curvature * (t_tol + self.reference(r, scale)) + 4.0 * U * scale * self.curvature.max(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `2 D / c` bound against the exact answer for two concentric spheres `rho` and `rho - D`, over a grid of
    /// radii, displacements and incidence cosines with `rho c^2 / 2 >= D` (the rays outside the band).
    #[test]
    fn two_d_over_c_bounds_concentric_spheres_outside_the_band() {
        let mut worst: f64 = 0.0;
        for rho in [0.1, 0.25, 1.0, 4.0] {
            for d in [1e-7, 1e-5, 3e-5, 1e-3] {
                for k in 1..=2000 {
                    let c = k as f64 / 2000.0;
                    if rho * c * c / 2.0 < d {
                        continue;
                    }
                    // Impact parameter b = rho sin(theta); hit distances from the tangent plane's foot.
                    let b = rho * (1.0 - c * c).sqrt();
                    let dt = (rho * rho - b * b).sqrt() - ((rho - d) * (rho - d) - b * b).sqrt();
                    worst = worst.max(dt / (2.0 * d / c));
                }
            }
        }
        assert!(worst <= 1.0, "exact / bound reached {worst}");
        // And the bound is not slack by orders of magnitude: at the band's edge it is within a factor 2.
        assert!(worst > 0.5, "bound unexpectedly loose: {worst}");
    }

    #[test]
    fn tolerances_grow_with_the_references_error() {
        let b = Bounds { delta_mesh: 2e-5, delta_normal: 5e-5, curvature: 4.0, mitsuba_ulps: 16.0, eps: 1e-5 };
        let (scale, cos, t) = (5.0, 0.5, 4.0);
        let exact = b.t_tol(Reference::Exact, scale, cos, t);
        let mesh = b.t_tol(Reference::Trimesh, scale, cos, t);
        let mitsuba = b.t_tol(Reference::Mitsuba, scale, cos, t);
        let camera = b.t_tol(Reference::MitsubaCamera, scale, cos, t);
        assert!(exact < mesh && mesh < mitsuba && mitsuba < camera);
        // 2 (eps + 8 u scale) / c + 2 u t for the closed form.
        assert!((exact - (2.0 * (1e-5 + 8.0 * U * 5.0) / 0.5 + 2.0 * U * 4.0)).abs() < 1e-15);
        assert!(b.angle_tol(Reference::Exact, scale, exact) < b.angle_tol(Reference::Trimesh, scale, mesh));
    }
}
