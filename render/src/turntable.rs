//! The one turntable loop: trace a field from every camera, shade each frame, write the frames as a GIF (and
//! PNGs). The render job and every training task's previews go through it.

use crate::output::{to_rgb8, write_gif, write_png};
use crate::shade::shade_into;
use crate::{Camera, Result, Shading, TraceImage, TraceSettings, trace_into};
use image::RgbImage;
use nsr_sdf::{Sdf, Vec3};
use std::path::Path;

/// A rendered turntable.
pub struct Frames {
    /// One image per camera.
    pub images: Vec<RgbImage>,
    /// Pixels whose ray hit the surface, over all frames.
    pub hits: usize,
}

/// Traces `field` from each of `cameras` (which share one image size), shading every frame with the light
/// `shading` gives for its camera and `albedo` at each hit point, on a black background.
///
/// # Panics
/// If `cameras` is empty or the cameras differ in image size.
pub fn render_turntable<S: Sdf + ?Sized>(
    field: &S,
    cameras: &[Camera],
    settings: &TraceSettings,
    shading: impl Fn(&Camera) -> Shading,
    albedo: &(dyn Fn(Vec3) -> Vec3 + Sync),
) -> Frames {
    let first = cameras.first().expect("a turntable has at least one camera");
    let (w, h) = (first.width, first.height);
    let mut frame = TraceImage::new(*first);
    let mut colors = vec![Vec3::zeros(); w * h];
    let mut frames = Frames { images: Vec::with_capacity(cameras.len()), hits: 0 };
    for cam in cameras {
        assert_eq!((cam.width, cam.height), (w, h), "turntable cameras differ in image size");
        trace_into(field, cam, settings, &mut frame);
        shade_into(&frame, &shading(cam), albedo, Vec3::zeros(), &mut colors);
        frames.hits += frame.hit_count();
        frames.images.push(to_rgb8(&colors, w, h));
    }
    frames
}

/// Which frames [`write_turntable`] also writes as PNG.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stills {
    /// None.
    None,
    /// The first, beside the GIF with the extension `.png` (a still for documents).
    First,
    /// Every frame, as `<gif without extension>/frame_NNN.png`.
    All,
}

/// Writes `images` as a looping GIF at `fps` and the PNG `stills`.
pub fn write_turntable(gif: &Path, images: &[RgbImage], fps: u32, stills: Stills) -> Result<()> {
    write_gif(gif, images, fps)?;
    match stills {
        Stills::None => Ok(()),
        Stills::First => write_png(&gif.with_extension("png"), &images[0]),
        Stills::All => {
            let dir = gif.with_extension("");
            images.iter().enumerate().try_for_each(|(k, img)| write_png(&dir.join(format!("frame_{k:03}.png")), img))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Turntable;
    use nsr_sdf::primitives::Sphere;

    #[test]
    fn frames_hit_where_the_sphere_is_and_files_land() {
        let cams = Turntable::ANALYTIC.cameras(16, 12).unwrap();
        let s = Sphere::new(Vec3::zeros(), 1.0);
        let frames = render_turntable(&s, &cams, &TraceSettings::default(), |_| Shading::Unlit, &|_| Vec3::repeat(1.0));
        assert_eq!(frames.images.len(), 20);
        // Every view sees the unit sphere centred: the middle pixel is white, the corner black.
        for img in &frames.images {
            assert_eq!(img.get_pixel(8, 6).0, [255; 3]);
            assert_eq!(img.get_pixel(0, 0).0, [0; 3]);
        }
        assert!(frames.hits > 0 && frames.hits < 20 * 16 * 12);
        let dir = std::env::temp_dir().join(format!("nsr-turntable-{}", std::process::id()));
        write_turntable(&dir.join("t.gif"), &frames.images, 10, Stills::All).unwrap();
        write_turntable(&dir.join("u.gif"), &frames.images, 10, Stills::First).unwrap();
        assert!(dir.join("t/frame_019.png").is_file() && dir.join("u.png").is_file() && dir.join("u.gif").is_file());
        std::fs::remove_dir_all(dir).ok();
    }
}
