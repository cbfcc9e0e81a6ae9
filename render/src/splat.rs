//! Point clouds drawn as depth-tested discs: the course's `part_2_input.gif`, the cloud a network is fitted to.

use crate::Camera;
use nalgebra::Matrix3;
use nsr_sdf::Vec3;

/// Draws `points` with `color(p)` as discs of `radius_px` pixels, nearest point winning, onto a black image.
/// Returns one colour per pixel, rows from the top. Points behind the camera or off-screen are skipped.
pub fn splat_points(camera: &Camera, points: &[Vec3], radius_px: f32, color: impl Fn(Vec3) -> Vec3) -> Vec<Vec3> {
    let (w, h) = (camera.width, camera.height);
    let mut depth = vec![f32::INFINITY; w * h];
    let mut out = vec![Vec3::zeros(); w * h];
    // A point p seen through pixel coordinates (u, v) satisfies p - eye = c (corner + u du + v dv).
    let Some(inv) = Matrix3::from_columns(&[camera.du, camera.dv, camera.corner]).try_inverse() else {
        return out;
    };
    let r = radius_px.max(0.5);
    let reach = r.ceil() as i64;
    for &p in points {
        let q = inv * (p - camera.eye);
        if !(q.z > 0.0 && q.iter().all(|v| v.is_finite())) {
            continue;
        }
        let (u, v) = (q.x / q.z, q.y / q.z);
        let (ci, cj) = (u.floor() as i64, v.floor() as i64);
        let c = color(p);
        for j in (cj - reach).max(0)..=(cj + reach).min(h as i64 - 1) {
            for i in (ci - reach).max(0)..=(ci + reach).min(w as i64 - 1) {
                let (du, dv) = (i as f32 + 0.5 - u, j as f32 + 0.5 - v);
                let k = j as usize * w + i as usize;
                if du * du + dv * dv <= r * r && q.z < depth[k] {
                    depth[k] = q.z;
                    out[k] = c;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_lands_where_its_ray_leaves() {
        let cam = Camera::look_at(Vec3::new(0.3, -3.0, 0.2), Vec3::zeros(), Vec3::z(), 1.5, 40, 30).unwrap();
        // The point 2 units along the ray through pixel (31, 7) must light that pixel.
        let p = cam.ray(31, 7).at(2.0);
        let img = splat_points(&cam, &[p], 0.5, |_| Vec3::new(1.0, 0.0, 0.0));
        let lit: Vec<usize> = (0..img.len()).filter(|&k| img[k].x > 0.0).collect();
        assert_eq!(lit, vec![7 * 40 + 31]);
    }

    #[test]
    fn nearer_points_win_and_points_behind_are_skipped() {
        let cam = Camera::look_at(Vec3::new(0.0, -3.0, 0.0), Vec3::zeros(), Vec3::z(), 1.0, 9, 9).unwrap();
        let far = Vec3::new(0.0, 1.0, 0.0);
        let near = Vec3::new(0.0, -1.0, 0.0);
        let behind = Vec3::new(0.0, -5.0, 0.0);
        let img = splat_points(&cam, &[far, near, behind], 1.0, |p| Vec3::new(p.y + 10.0, 0.0, 0.0));
        assert_eq!(img[4 * 9 + 4].x, 9.0);
        assert_eq!(img.iter().filter(|c| c.x > 0.0).count(), 5, "a disc of radius 1 covers 5 pixel centres");
    }
}
