//! Rendering and scoring posed views with a trained checkpoint, the way its training rendered them: its own
//! renderer and sampler settings, the networks frozen ([`FrozenField`]) over the run's scene box, and for a surface
//! (VolSDF, NeuS) the normals of the trunk's distance network at the expected depth.
//!
//! Each view gives four pictures ([`RenderedView::save`]): the composited colour; the expected depth
//! `sum w t / sum w` where the opacity `sum w` exceeds [`SURFACE_OPACITY`], as gray falling linearly from 255 at
//! `sampler.min_depth` to 1 at `sampler.max_depth` (clamped; so near is bright, and anything hit stays distinct
//! from the black of pixels with no surface); the opacity as gray (0 to 255); and for a surface the normal at the
//! expected-depth point as `0.5 (n + 1)`, black where the opacity is at most [`SURFACE_OPACITY`]. A raw density
//! (NeRF) has no surface, so no normal picture.

use super::field::FrozenField;
use super::saved::{SavedImages, load_networks};
use crate::data::posed::PosedView;
use crate::eval::{psnr, ssim};
use crate::model::{NeuralSdf, RadianceNetwork};
use crate::{Error, Result};
use image::{GrayImage, Luma, RgbImage};
use nsr_render::Camera;
use nsr_render::output::to_rgb8;
use nsr_render::volume::{VolumeImage, VolumeSettings, render_image};
use nsr_sdf::{Points, Sdf, Vec3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Pixels whose opacity exceeds this have a surface: an expected depth and (for a surface model) a normal.
pub const SURFACE_OPACITY: f32 = 0.5;

/// A checkpoint's networks, ready to render views with the run's settings.
pub struct ViewRenderer {
    field: FrozenField,
    settings: VolumeSettings,
    /// The trunk's distance network, for a model with a surface.
    surface: Option<NeuralSdf>,
}

/// One rendered view.
#[derive(Clone, Debug)]
pub struct RenderedView {
    /// What the volume renderer gave per pixel.
    pub image: VolumeImage,
    /// The expected depth where the opacity exceeds [`SURFACE_OPACITY`].
    pub depth: Vec<Option<f32>>,
    /// The unit normal at the expected-depth point, for a model with a surface (`None` per pixel without one).
    pub normal: Option<Vec<Option<Vec3>>>,
    /// The sampler's `[min_depth, max_depth]`, the range the depth picture spans.
    pub depth_range: [f32; 2],
}

/// A view rendered and compared with its image.
#[derive(Clone, Debug, Serialize)]
pub struct ViewScore {
    /// The view's position in the transforms file's `frames`.
    pub index: usize,
    /// The image it was compared with.
    pub image: PathBuf,
    /// PSNR in dB ([`crate::eval::psnr`]).
    pub psnr: f64,
    /// SSIM ([`crate::eval::ssim`]).
    pub ssim: f64,
    /// [`RenderedView::thickness`]: `None` when no pixel has a surface.
    pub thickness: Option<f64>,
}

impl ViewRenderer {
    /// The renderer of `net`, trained as `saved` describes.
    pub fn new(net: &RadianceNetwork, saved: &SavedImages) -> Result<Self> {
        let settings = saved.settings(net)?;
        let bounds = saved.bounds();
        let has_surface = saved.images.has_surface();
        let surface = has_surface.then(|| NeuralSdf::new(&net.distance_network(), bounds));
        Ok(Self { field: FrozenField::for_images(net, bounds, &settings, has_surface), settings, surface })
    }

    /// The renderer of the image-training checkpoint at `path` (a directory or its `checkpoint.json`), with the
    /// run's description.
    pub fn load(path: &Path) -> Result<(Self, SavedImages)> {
        let (net, saved) = load_networks(path)?;
        Ok((Self::new(&net, &saved)?, saved))
    }

    /// The volume renderer's settings (the run's `renderer` and `sampler`).
    pub fn settings(&self) -> &VolumeSettings {
        &self.settings
    }

    /// Whether the model has a surface (so its views have normals).
    pub fn has_surface(&self) -> bool {
        self.surface.is_some()
    }

    /// Renders every pixel of `camera`.
    pub fn render(&self, camera: &Camera) -> RenderedView {
        let image = render_image(&self.field, camera, &self.settings);
        let px = &image.pixels;
        let depth: Vec<Option<f32>> = px
            .depth
            .iter()
            .zip(&px.opacity)
            .map(|(&d, &a)| (a > SURFACE_OPACITY).then(|| d / a).filter(|d| d.is_finite()))
            .collect();
        let normal = self.surface.as_ref().map(|sdf| {
            let hits: Vec<(usize, Vec3)> = depth
                .iter()
                .enumerate()
                .filter_map(|(k, d)| d.map(|d| (k, camera.ray(k % camera.width, k / camera.width).at(d))))
                .collect();
            let coord = |a: usize| hits.iter().map(|(_, p)| p[a]).collect::<Vec<f32>>();
            let (x, y, z) = (coord(0), coord(1), coord(2));
            let mut n = vec![Vec3::zeros(); hits.len()];
            sdf.normal_batch(Points::new(&x, &y, &z), &mut n);
            let mut out = vec![None; depth.len()];
            for ((k, _), n) in hits.iter().zip(n) {
                out[*k] = Some(n);
            }
            out
        });
        RenderedView { image, depth, normal, depth_range: [self.settings.min_depth, self.settings.max_depth] }
    }

    /// Renders `view`'s camera and compares the colours with its image.
    pub fn score(&self, view: &PosedView) -> Result<ViewScore> {
        let cam = view.camera();
        let rendered = self.render(cam);
        let rgb = rendered.rgb();
        Ok(ViewScore {
            index: view.file_index(),
            image: view.path().to_path_buf(),
            psnr: psnr(&rgb, view.image())?,
            ssim: ssim(&rgb, view.image(), cam.width, cam.height)?,
            thickness: rendered.thickness(),
        })
    }
}

impl RenderedView {
    fn size(&self) -> (usize, usize) {
        (self.image.camera.width, self.image.camera.height)
    }

    /// How thick the surface looks: the mean, over the pixels whose opacity exceeds [`SURFACE_OPACITY`], of the
    /// spread of their weights along the ray ([`nsr_render::volume::VolumeRays::spread`], scene units). A sharp
    /// surface gives about one sample interval, a blurred one (large beta, small s) more; `None` when no pixel
    /// has a surface.
    pub fn thickness(&self) -> Option<f64> {
        let px = &self.image.pixels;
        let hit: Vec<f64> =
            px.spread.iter().zip(&px.opacity).filter(|&(_, &a)| a > SURFACE_OPACITY).map(|(&s, _)| s as f64).collect();
        (!hit.is_empty()).then(|| hit.iter().sum::<f64>() / hit.len() as f64)
    }

    /// The composited colours, `3 (j width + i) + channel` (the layout [`psnr`] and [`ssim`] compare).
    pub fn rgb(&self) -> Vec<f32> {
        self.image.pixels.rgb()
    }

    /// The colour picture.
    pub fn colour_png(&self) -> RgbImage {
        let (w, h) = self.size();
        to_rgb8(&self.image.pixels.colour, w, h)
    }

    /// The depth picture (see the module docs for the mapping).
    pub fn depth_png(&self) -> GrayImage {
        let (w, h) = self.size();
        let [near, far] = self.depth_range;
        GrayImage::from_fn(w as u32, h as u32, |i, j| {
            Luma([match self.depth[j as usize * w + i as usize] {
                Some(d) => (1.0 + 254.0 * ((far - d) / (far - near)).clamp(0.0, 1.0)).round() as u8,
                None => 0,
            }])
        })
    }

    /// The opacity picture.
    pub fn opacity_png(&self) -> GrayImage {
        let (w, h) = self.size();
        let a = &self.image.pixels.opacity;
        GrayImage::from_fn(w as u32, h as u32, |i, j| {
            Luma([(a[j as usize * w + i as usize].clamp(0.0, 1.0) * 255.0).round() as u8])
        })
    }

    /// The normal picture, for a model with a surface.
    pub fn normal_png(&self) -> Option<RgbImage> {
        let (w, h) = self.size();
        let n = self.normal.as_ref()?;
        let colours: Vec<Vec3> = n.iter().map(|n| n.map_or(Vec3::zeros(), |n| (n + Vec3::repeat(1.0)) * 0.5)).collect();
        Some(to_rgb8(&colours, w, h))
    }

    /// Writes `<dir>/<index>_colour.png`, `_depth.png`, `_opacity.png` and (with a surface) `_normal.png`,
    /// creating `dir`; returns the paths written.
    pub fn save(&self, dir: &Path, index: usize) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.into(), source })?;
        let path = |what: &str| dir.join(format!("{index}_{what}.png"));
        let save = |p: PathBuf, r: image::ImageResult<()>| {
            r.map(|()| p.clone()).map_err(|source| nsr_render::Error::Image { path: p.display().to_string(), source })
        };
        let mut written = vec![
            save(path("colour"), self.colour_png().save(path("colour")))?,
            save(path("depth"), self.depth_png().save(path("depth")))?,
            save(path("opacity"), self.opacity_png().save(path("opacity")))?,
        ];
        if let Some(normal) = self.normal_png() {
            written.push(save(path("normal"), normal.save(path("normal")))?);
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_render::volume::VolumeRays;

    fn view(depth: Vec<Option<f32>>, opacity: Vec<f32>, normal: Option<Vec<Option<Vec3>>>) -> RenderedView {
        let camera = Camera::look_at(Vec3::new(0.0, -4.0, 0.0), Vec3::zeros(), Vec3::z(), 2.0, 2, 2).unwrap();
        let n = depth.len();
        let pixels = VolumeRays {
            colour: vec![Vec3::new(0.0, 0.5, 1.0); n],
            depth: depth.iter().zip(&opacity).map(|(d, a)| d.unwrap_or(0.0) * a).collect(),
            spread: (0..n).map(|k| [0.1, 0.2, 0.9, 0.3][k % 4]).collect(),
            opacity,
            normal: None,
        };
        RenderedView { image: VolumeImage { camera, pixels }, depth, normal, depth_range: [2.0, 6.0] }
    }

    #[test]
    fn pictures_map_depth_opacity_and_normals_as_documented() {
        let n = Some(vec![Some(Vec3::x()), Some(-Vec3::z()), None, Some(Vec3::y())]);
        let v = view(vec![Some(2.0), Some(4.0), None, Some(7.0)], vec![1.0, 0.8, 0.2, 0.6], n);
        let depth: Vec<u8> = v.depth_png().pixels().map(|p| p.0[0]).collect();
        // Near is 255, the middle 128, past far clamps to 1, no surface is 0.
        assert_eq!(depth, [255, 128, 0, 1]);
        let opacity: Vec<u8> = v.opacity_png().pixels().map(|p| p.0[0]).collect();
        assert_eq!(opacity, [255, 204, 51, 153]);
        let normal: Vec<[u8; 3]> = v.normal_png().unwrap().pixels().map(|p| p.0).collect();
        assert_eq!(normal, [[255, 128, 128], [128, 128, 0], [0, 0, 0], [128, 255, 128]]);
        assert_eq!(v.colour_png().get_pixel(1, 1).0, [0, 128, 255]);
        assert_eq!(&v.rgb()[..3], [0.0, 0.5, 1.0]);
        assert!(view(vec![None; 4], vec![0.0; 4], None).normal_png().is_none());
        // The three pixels above the surface opacity (spreads 0.1, 0.2 and 0.3; not the 0.9 of the faint one).
        assert!((v.thickness().unwrap() - 0.2).abs() < 1e-7);
        assert_eq!(view(vec![None; 4], vec![0.2; 4], None).thickness(), None);
    }
}
