//! Pinhole cameras in the SPEC section 2 conventions.
//!
//! Every camera reduces to one affine map from pixel coordinates to an (unnormalised) ray direction:
//! `dir(i, j) = corner + (i + 0.5) du + (j + 0.5) dv`, with `i` the column from the left and `j` the row
//! from the top. Look-at cameras and NeRF-synthetic poses differ only in how they fill `corner`, `du`, `dv`,
//! which keeps ray generation one vectorisable formula for the tracer.

use crate::{Error, Result};
use nalgebra::{Matrix3, Matrix4};
use nsr_sdf::Vec3;

/// A ray `origin + t dir` with unit `dir`, so `t` is a Euclidean distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Start point (the camera centre).
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

impl Ray {
    /// The point at distance `t` along the ray.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// A pinhole camera producing `width x height` rays through pixel centres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera centre: the origin of every ray.
    pub eye: Vec3,
    /// Unnormalised direction through the image corner `(0, 0)` (top-left pixel's outer corner).
    pub corner: Vec3,
    /// Direction change per pixel to the right.
    pub du: Vec3,
    /// Direction change per pixel downwards.
    pub dv: Vec3,
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
}

impl Camera {
    /// A perspective camera at `eye` looking at `target` with world `up` up in the image.
    ///
    /// `focal` is in NDC units: the shorter image side spans `[-1, 1]` and `tan(half-FOV) = 1 / focal`
    /// across it, so `focal = 1` gives a 90 degree field of view (PyTorch3D's convention, which the course used).
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, focal: f32, width: usize, height: usize) -> Result<Self> {
        check_size(width, height)?;
        if !(focal.is_finite() && focal > 0.0) {
            return Err(Error::Camera(format!("focal length must be finite and > 0, got {focal}")));
        }
        if !(eye.iter().chain(target.iter()).chain(up.iter()).all(|v| v.is_finite())) {
            return Err(Error::Camera("eye, target and up must be finite".into()));
        }
        let forward = target - eye;
        if forward.norm() <= f32::EPSILON * eye.norm().max(1.0) {
            return Err(Error::Camera("eye and target coincide".into()));
        }
        let forward = forward.normalize();
        let right = forward.cross(&up);
        if right.norm() <= 1e-6 * up.norm() || up.norm() == 0.0 {
            return Err(Error::Camera("up is zero or parallel to the viewing direction".into()));
        }
        let right = right.normalize();
        let cam_up = right.cross(&forward);
        // x_ndc = (2(i + 0.5) - W) / s, y_ndc = (H - 2(j + 0.5)) / s; dir = forward + x/f right + y/f up.
        let s = width.min(height) as f32;
        let scale = 2.0 / (s * focal);
        let du = right * scale;
        let dv = -cam_up * scale;
        let corner = forward - du * (width as f32 * 0.5) - dv * (height as f32 * 0.5);
        Ok(Self { eye, corner, du, dv, width, height })
    }

    /// A NeRF-synthetic camera from its 4x4 camera-to-world matrix (OpenGL: the camera looks along -z,
    /// y up, x right) and horizontal field of view `camera_angle_x` (radians), for a `width x height` image.
    /// Pixel `(i, j)` looks along `R ((i + 0.5 - W/2) / f, -(j + 0.5 - H/2) / f, -1)`, `f = W / (2 tan(angle / 2))`.
    pub fn from_nerf(c2w: &Matrix4<f32>, camera_angle_x: f32, width: usize, height: usize) -> Result<Self> {
        check_size(width, height)?;
        if !(camera_angle_x.is_finite() && camera_angle_x > 0.0 && camera_angle_x < std::f32::consts::PI) {
            return Err(Error::Camera(format!("camera_angle_x must be in (0, pi), got {camera_angle_x}")));
        }
        if !c2w.iter().all(|v| v.is_finite()) {
            return Err(Error::Camera("transform_matrix has non-finite entries".into()));
        }
        let rot: Matrix3<f32> = c2w.fixed_view::<3, 3>(0, 0).into();
        if rot.determinant().abs() < 1e-6 {
            return Err(Error::Camera("transform_matrix rotation is singular".into()));
        }
        let focal = 0.5 * width as f32 / (0.5 * camera_angle_x).tan();
        let (x, y, z) = (rot.column(0).into_owned(), rot.column(1).into_owned(), rot.column(2).into_owned());
        let du = x / focal;
        let dv = -y / focal;
        let corner = -z - du * (width as f32 * 0.5) - dv * (height as f32 * 0.5);
        Ok(Self { eye: c2w.fixed_view::<3, 1>(0, 3).into(), corner, du, dv, width, height })
    }

    /// A NeRF-synthetic pose of this camera: `(c2w, camera_angle_x)` such that [`Camera::from_nerf`] of them at
    /// this size gives the same rays (to f32 rounding), for writing posed datasets. The rotation's columns are the
    /// camera's right (`du` scaled to unit length), up (`-dv`, the same scale) and backward (minus the direction
    /// through the image centre) axes, the translation its eye, and `camera_angle_x = 2 atan(W |du| / 2)`.
    /// For a [`Camera::look_at`] camera (square pixels, orthogonal axes) the rotation is orthonormal.
    pub fn nerf_pose(&self) -> (Matrix4<f32>, f32) {
        let focal = 1.0 / self.du.cast::<f64>().norm();
        let (w, h) = (self.width as f32, self.height as f32);
        let x = self.du * focal as f32;
        let y = -self.dv * focal as f32;
        let z = -(self.corner + self.du * (0.5 * w) + self.dv * (0.5 * h));
        let mut c2w = Matrix4::identity();
        for (c, axis) in [x, y, z, self.eye].iter().enumerate() {
            c2w.fixed_view_mut::<3, 1>(0, c).copy_from(axis);
        }
        let angle = 2.0 * (0.5 * self.width as f64 / focal).atan();
        (c2w, angle as f32)
    }

    /// The same camera for another image size, keeping the field of view (used to resample datasets).
    pub fn resized(&self, width: usize, height: usize) -> Result<Self> {
        check_size(width, height)?;
        let du = self.du * (self.width as f32 / width as f32);
        let dv = self.dv * (self.height as f32 / height as f32);
        Ok(Self { width, height, du, dv, ..*self })
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// Unnormalised direction through the centre of pixel `(i, j)`.
    pub fn direction(&self, i: usize, j: usize) -> Vec3 {
        self.corner + self.du * (i as f32 + 0.5) + self.dv * (j as f32 + 0.5)
    }

    /// The ray through the centre of pixel `(i, j)` (column `i` from the left, row `j` from the top).
    pub fn ray(&self, i: usize, j: usize) -> Ray {
        Ray { origin: self.eye, dir: self.direction(i, j).normalize() }
    }

    /// The same ray in f64 (origin, unit direction), from the f32 affine map the tracer uses: for references.
    pub fn ray_f64(&self, i: usize, j: usize) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        (self.eye.cast::<f64>(), self.direction(i, j).cast::<f64>().normalize())
    }
}

fn check_size(width: usize, height: usize) -> Result<()> {
    const MAX_SIDE: usize = 1 << 15;
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(Error::Camera(format!("image size must be in 1..={MAX_SIDE} per side, got {width}x{height}")));
    }
    Ok(())
}

/// Which world axis is up for [`surround`] cameras (`y` or `z` in configs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// `(0, 1, 0)`: eyes at height 1 on a circle in the xz plane (the point-cloud results).
    Y,
    /// `(0, 0, 1)`: eyes at height 2 on a circle in the xy plane (the analytic and VolSDF renders).
    Z,
}

/// The course's turntable: `n` cameras at `t in linspace(0, 2 pi, n + 1)[:-1]`, radius `radius`, looking at the
/// origin. Up z: `eye = (cos(t + pi/2) R, sin(t + pi/2) R, 2)`; up y: `eye = (cos(t + pi/2) R, 1, -sin(t + pi/2) R)`.
pub fn surround(n: usize, radius: f32, focal: f32, up: UpAxis, width: usize, height: usize) -> Result<Vec<Camera>> {
    if n == 0 {
        return Err(Error::Camera("a turntable needs at least one frame".into()));
    }
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64 + std::f64::consts::FRAC_PI_2;
            let (c, s) = ((t.cos() * radius as f64) as f32, (t.sin() * radius as f64) as f32);
            let (eye, up) = match up {
                UpAxis::Z => (Vec3::new(c, s, 2.0), Vec3::z()),
                UpAxis::Y => (Vec3::new(c, 1.0, -s), Vec3::y()),
            };
            Camera::look_at(eye, Vec3::zeros(), up, focal, width, height)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn centre_pixel_looks_at_target_and_world_up_is_up() {
        let cam = Camera::look_at(Vec3::new(0.0, -3.0, 0.0), Vec3::zeros(), Vec3::z(), 1.0, 2, 2).unwrap();
        // Between the four pixels of a 2x2 image lies the optical axis: the mean direction is +y.
        let mean = (0..2).flat_map(|j| (0..2).map(move |i| (i, j))).map(|(i, j)| cam.ray(i, j).dir).sum::<Vec3>();
        assert_relative_eq!(mean.normalize(), Vec3::y(), epsilon = 1e-6);
        // Top row looks up (+z), left column looks left (-x for a camera looking along +y with z up).
        assert!(cam.ray(0, 0).dir.z > 0.0 && cam.ray(0, 1).dir.z < 0.0);
        assert!(cam.ray(0, 0).dir.x < 0.0 && cam.ray(1, 0).dir.x > 0.0);
    }

    #[test]
    fn focal_one_is_ninety_degrees() {
        // The outer corner of the right-most pixel column is at x_ndc = 1: 45 degrees off axis when f = 1.
        let cam = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::zeros(), Vec3::y(), 1.0, 64, 64).unwrap();
        let edge = (cam.corner + cam.du * 64.0 + cam.dv * 32.0).normalize();
        assert_relative_eq!(edge.angle(&-Vec3::z()), std::f32::consts::FRAC_PI_4, epsilon = 1e-6);
    }

    #[test]
    fn nerf_pose_matches_spec_formula() {
        let c2w = Matrix4::new(
            0.0, 0.0, 1.0, 4.0, //
            1.0, 0.0, 0.0, 0.0, //
            0.0, 1.0, 0.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let (w, h, angle) = (40usize, 30usize, 0.69f32);
        let cam = Camera::from_nerf(&c2w, angle, w, h).unwrap();
        let f = 0.5 * w as f32 / (0.5 * angle).tan();
        for (i, j) in [(0, 0), (13, 29), (39, 7)] {
            let local = Vec3::new((i as f32 + 0.5 - w as f32 / 2.0) / f, -(j as f32 + 0.5 - h as f32 / 2.0) / f, -1.0);
            let expect = (c2w.fixed_view::<3, 3>(0, 0) * local).normalize();
            assert_relative_eq!(cam.ray(i, j).dir, expect, epsilon = 1e-6);
        }
        assert_eq!(cam.eye, Vec3::new(4.0, 0.0, 0.0));
    }

    #[test]
    fn nerf_poses_give_back_the_same_rays() {
        // A look-at camera (the render job's) and a NeRF camera, each written as a pose and read back.
        let look = Camera::look_at(Vec3::new(1.0, -3.0, 2.5), Vec3::zeros(), Vec3::z(), 1.3, 40, 24).unwrap();
        let c2w = Matrix4::new(
            0.0, 0.0, 1.0, 4.0, //
            1.0, 0.0, 0.0, 0.5, //
            0.0, 1.0, 0.0, -1.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        let nerf = Camera::from_nerf(&c2w, 0.69, 17, 31).unwrap();
        for cam in [look, nerf] {
            let (pose, angle) = cam.nerf_pose();
            let back = Camera::from_nerf(&pose, angle, cam.width, cam.height).unwrap();
            assert_eq!(back.eye, cam.eye);
            for (i, j) in [(0, 0), (cam.width - 1, cam.height - 1), (cam.width / 2, 3), (5, cam.height / 2)] {
                // f32 rounding of the focal through tan(atan(.)) and of the corner's sum: a few ulps of 1.
                assert_relative_eq!(back.ray(i, j).dir, cam.ray(i, j).dir, epsilon = 1e-6);
            }
            let r = pose.fixed_view::<3, 3>(0, 0).into_owned();
            assert_relative_eq!(r.transpose() * r, Matrix3::identity(), epsilon = 1e-6);
        }
        assert_relative_eq!(nerf.nerf_pose().1, 0.69, epsilon = 1e-6);
    }

    #[test]
    fn surround_matches_spec_eyes() {
        let cams = surround(4, 3.0, 1.0, UpAxis::Z, 8, 8).unwrap();
        assert_relative_eq!(cams[0].eye, Vec3::new(0.0, 3.0, 2.0), epsilon = 1e-6);
        assert_relative_eq!(cams[1].eye, Vec3::new(-3.0, 0.0, 2.0), epsilon = 1e-6);
        let cams = surround(4, 3.0, 2.0, UpAxis::Y, 8, 8).unwrap();
        assert_relative_eq!(cams[0].eye, Vec3::new(0.0, 1.0, -3.0), epsilon = 1e-6);
        assert_relative_eq!(cams[1].eye, Vec3::new(-3.0, 1.0, 0.0), epsilon = 1e-6);
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let o = Vec3::zeros();
        assert!(Camera::look_at(o, o, Vec3::z(), 1.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::z(), o, Vec3::z(), 1.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::x(), o, Vec3::z(), 0.0, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::x(), o, Vec3::z(), f32::NAN, 8, 8).is_err());
        assert!(Camera::look_at(Vec3::x(), o, Vec3::z(), 1.0, 0, 8).is_err());
        assert!(Camera::look_at(Vec3::new(f32::INFINITY, 0.0, 0.0), o, Vec3::z(), 1.0, 8, 8).is_err());
        assert!(Camera::from_nerf(&Matrix4::zeros(), 0.7, 8, 8).is_err());
        assert!(Camera::from_nerf(&Matrix4::identity(), 0.0, 8, 8).is_err());
        assert!(surround(0, 3.0, 1.0, UpAxis::Z, 8, 8).is_err());
    }
}
