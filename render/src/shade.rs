//! Turning traced frames into colours: an albedo per hit point times a light model; black where rays miss.
//!
//! Colours are linear RGB in `[0, 1]`. The Lambert model with `ambient = 0` is exactly what a diffuse BSDF
//! under a directional light of irradiance pi gives in a physically based renderer (`albedo / pi * E * cos`),
//! which is how the verification suite reproduces it in Mitsuba.

use crate::{Camera, TraceImage};
use nsr_sdf::Vec3;
use rayon::prelude::*;

/// A light model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shading {
    /// The albedo itself (the course's rainbow renders).
    Unlit,
    /// The unit normal mapped to a colour, `0.5 (n + 1)`.
    Normals,
    /// Diffuse: `albedo (ambient + (1 - ambient) max(0, n . l))` for unit `to_light`.
    Lambert {
        /// Unit direction from the surface towards the light.
        to_light: Vec3,
        /// Share of the albedo seen without light.
        ambient: f32,
    },
    /// Lambert plus a white Phong highlight `specular max(0, r . v)^shininess`.
    Phong {
        /// Unit direction from the surface towards the light.
        to_light: Vec3,
        /// Share of the albedo seen without light.
        ambient: f32,
        /// Strength of the highlight.
        specular: f32,
        /// Phong exponent (larger is a smaller highlight).
        shininess: f32,
    },
}

impl Shading {
    /// A light from above-front-left, a common key light for previews.
    pub fn default_lambert() -> Self {
        Shading::Lambert { to_light: Vec3::new(-0.4, 0.5, 0.77).normalize(), ambient: 0.15 }
    }

    /// The colour of a surface point with unit normal `n`, albedo `albedo`, seen along unit `view` (towards the eye).
    pub fn color(&self, albedo: Vec3, n: Vec3, view: Vec3) -> Vec3 {
        match *self {
            Shading::Unlit => albedo,
            Shading::Normals => (n + Vec3::repeat(1.0)) * 0.5,
            Shading::Lambert { to_light, ambient } => albedo * (ambient + (1.0 - ambient) * n.dot(&to_light).max(0.0)),
            Shading::Phong { to_light, ambient, specular, shininess } => {
                let diffuse = albedo * (ambient + (1.0 - ambient) * n.dot(&to_light).max(0.0));
                let reflected = n * (2.0 * n.dot(&to_light)) - to_light;
                let highlight =
                    if n.dot(&to_light) > 0.0 { reflected.dot(&view).max(0.0).powf(shininess) } else { 0.0 };
                diffuse + Vec3::repeat(specular * highlight)
            }
        }
    }
}

/// The course's "rainbow" colour: `clamp(|p - center|, 0.02, 0.98)` per channel.
pub fn rainbow(center: Vec3) -> impl Fn(Vec3) -> Vec3 + Sync {
    move |p: Vec3| (p - center).abs().map(|v| v.clamp(0.02, 0.98))
}

/// Shades every pixel of `frame`: `albedo(hit point)` lit by `shading`, `background` where the ray missed.
/// Non-finite colours (a broken albedo function) are replaced by the background, never written out.
pub fn shade(
    frame: &TraceImage,
    shading: &Shading,
    albedo: &(dyn Fn(Vec3) -> Vec3 + Sync),
    background: Vec3,
) -> Vec<Vec3> {
    let mut out = vec![background; frame.t.len()];
    shade_into(frame, shading, albedo, background, &mut out);
    out
}

/// [`shade`] into a reused buffer of `width * height` colours.
///
/// A pixel is shaded where its `t` is finite (exactly the traced hits) and gets `background` elsewhere; every
/// colour is written once, row by row, so rows without a hit are plain fills.
pub fn shade_into(
    frame: &TraceImage,
    shading: &Shading,
    albedo: &(dyn Fn(Vec3) -> Vec3 + Sync),
    background: Vec3,
    out: &mut [Vec3],
) {
    let cam = &frame.camera;
    let w = cam.width;
    assert_eq!(out.len(), frame.t.len(), "shade_into: output size differs from the frame");
    assert_eq!(frame.normal.len(), frame.t.len(), "shade_into: normals and distances differ in size");
    // The traced bands, which the tracer sized to balance threads over the rows that can hold hits.
    let (rows, _) = frame.hit_bands();
    let band = rows.max(1) * w;
    out.par_chunks_mut(band).zip(frame.t.par_chunks(band)).zip(frame.normal.par_chunks(band)).enumerate().for_each(
        |(b, ((colors, t), normal))| {
            let rows = t.chunks(w).zip(normal.chunks(w)).zip(colors.chunks_mut(w));
            for (r, ((t, normal), colors)) in rows.enumerate() {
                shade_row(cam, b * band / w + r, Row { t, normal, colors }, shading, albedo, background);
            }
        },
    );
}

/// One image row of a frame and its colours.
struct Row<'a> {
    t: &'a [f32],
    normal: &'a [Vec3],
    colors: &'a mut [Vec3],
}

/// Shades row `j`: a row without a hit is one fill; otherwise each pixel gets `shading` of `albedo` at its hit
/// point, or `background` where it has no hit or that colour is not finite.
fn shade_row(
    cam: &Camera,
    j: usize,
    row: Row<'_>,
    shading: &Shading,
    albedo: &(dyn Fn(Vec3) -> Vec3 + Sync),
    background: Vec3,
) {
    let Row { t, normal, colors } = row;
    if !t.iter().fold(false, |any, t| any | t.is_finite()) {
        fill(colors, background);
        return;
    }
    for (i, ((c, &t), &n)) in colors.iter_mut().zip(t).zip(normal).enumerate() {
        let lit = t.is_finite().then(|| {
            let ray = cam.ray(i, j);
            shading.color(albedo(ray.at(t)), n, -ray.dir)
        });
        *c = lit.filter(|color| color.iter().all(|v| v.is_finite())).unwrap_or(background);
    }
}

/// Fills with one colour; black as a memset.
fn fill(colors: &mut [Vec3], color: Vec3) {
    if color == Vec3::zeros() { crate::zero::zero(colors) } else { colors.fill(color) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rainbow_is_clamped_abs_offset() {
        let f = rainbow(Vec3::new(1.0, 0.0, 0.0));
        assert_relative_eq!(f(Vec3::new(0.5, -0.3, 2.0)), Vec3::new(0.5, 0.3, 0.98));
        assert_relative_eq!(f(Vec3::new(1.0, 0.0, 0.0)), Vec3::repeat(0.02));
    }

    #[test]
    fn shade_colours_exactly_the_hits_on_background() {
        use crate::{Camera, TraceImage, TraceSettings, trace};
        use nsr_sdf::primitives::Sphere;
        let cam = Camera::look_at(Vec3::new(0.0, -3.0, 0.0), Vec3::zeros(), Vec3::z(), 1.0, 40, 30).unwrap();
        let bg = Vec3::new(0.1, 0.2, 0.3);
        let untraced = shade(&TraceImage::new(cam), &Shading::Unlit, &|_| Vec3::repeat(1.0), bg);
        assert!(untraced.iter().all(|c| *c == bg));
        let frame = trace(&Sphere::new(Vec3::zeros(), 1.0), &cam, &TraceSettings::default());
        let colors = shade(&frame, &Shading::Unlit, &|_| Vec3::repeat(1.0), bg);
        let lit = colors.iter().filter(|c| **c == Vec3::repeat(1.0)).count();
        // A disc of radius tan(asin(1/3)) * 15 = 5.3 px: about 88 pixels.
        assert!(lit > 60 && lit == frame.hit_count() && lit == frame.mask().iter().filter(|m| **m).count());
        assert_eq!(colors.iter().filter(|c| **c == bg).count(), colors.len() - lit);
    }

    /// Every colour equals the per-pixel definition (`Camera::ray`, its point at `t`, `Shading::color`) bit for bit,
    /// for each light, a width that is not a multiple of the span, a non-black background and an albedo that is NaN
    /// on part of the surface; and a reused buffer keeps nothing of its old contents.
    #[test]
    fn shade_into_equals_the_per_pixel_definition() {
        use crate::{Camera, TraceSettings, trace};
        use nsr_sdf::primitives::Torus;
        let cam = Camera::look_at(Vec3::new(0.3, -2.5, 1.2), Vec3::zeros(), Vec3::z(), 2.0, 37, 29).unwrap();
        let frame = trace(&Torus::new(Vec3::zeros(), 1.0, 0.3), &cam, &TraceSettings::default());
        assert!(frame.hit_count() > 200, "{}", frame.hit_count());
        let albedo = |p: Vec3| if p.x > 0.5 { Vec3::repeat(f32::NAN) } else { p.abs() };
        let phong = Shading::Phong { to_light: Vec3::new(0.0, 0.6, 0.8), ambient: 0.1, specular: 0.5, shininess: 8.0 };
        let bg = Vec3::new(0.1, 0.2, 0.3);
        let mut out = vec![Vec3::repeat(f32::NAN); cam.pixels()];
        for light in [Shading::Unlit, Shading::Normals, Shading::default_lambert(), phong] {
            shade_into(&frame, &light, &albedo, bg, &mut out);
            for j in 0..cam.height {
                for i in 0..cam.width {
                    let px = j * cam.width + i;
                    let ray = cam.ray(i, j);
                    let lit = frame
                        .is_hit(i, j)
                        .then(|| light.color(albedo(ray.at(frame.t[px])), frame.normal[px], -ray.dir));
                    let want = lit.filter(|c| c.iter().all(|v| v.is_finite())).unwrap_or(bg);
                    assert!(
                        out[px].iter().zip(want.iter()).all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{light:?} at {i}, {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn lambert_is_cosine_law() {
        let l = Vec3::new(0.0, 0.6, 0.8);
        let s = Shading::Lambert { to_light: l, ambient: 0.0 };
        assert_relative_eq!(s.color(Vec3::repeat(0.5), Vec3::z(), Vec3::z()), Vec3::repeat(0.4), epsilon = 1e-6);
        assert_eq!(s.color(Vec3::repeat(0.5), -Vec3::z(), Vec3::z()), Vec3::zeros());
    }

    #[test]
    fn phong_highlight_peaks_at_mirror_direction() {
        let l = Vec3::new(0.0, 0.6, 0.8);
        let s = Shading::Phong { to_light: l, ambient: 0.0, specular: 1.0, shininess: 20.0 };
        let mirror = Vec3::new(0.0, -0.6, 0.8);
        let peak = s.color(Vec3::zeros(), Vec3::z(), mirror);
        let off = s.color(Vec3::zeros(), Vec3::z(), Vec3::z());
        assert_relative_eq!(peak, Vec3::repeat(1.0), epsilon = 1e-5);
        assert!(off.x < 0.1);
    }
}
