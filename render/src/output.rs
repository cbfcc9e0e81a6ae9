//! Writing frames as PNG images and turntables as animated GIFs.

use crate::{Error, Result};
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbImage, RgbaImage};
use nsr_sdf::Vec3;
use std::path::Path;

/// Linear `[0, 1]` colours to an 8-bit image (values clamped; NaN becomes 0).
pub fn to_rgb8(colors: &[Vec3], width: usize, height: usize) -> RgbImage {
    assert_eq!(colors.len(), width * height, "to_rgb8: {} colours for a {width}x{height} image", colors.len());
    let quantise = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8; // NaN.clamp is NaN, `as u8` maps it to 0
    let bytes = colors.iter().flat_map(|c| [quantise(c.x), quantise(c.y), quantise(c.z)]).collect();
    RgbImage::from_raw(width as u32, height as u32, bytes).expect("buffer size checked above")
}

/// Writes one frame as PNG, creating the folder if needed.
pub fn write_png(path: &Path, image: &RgbImage) -> Result<()> {
    create_parent(path)?;
    image.save(path).map_err(|source| Error::Image { path: path.display().to_string(), source })
}

/// Writes frames as a looping animated GIF at `fps` frames per second, creating the folder if needed.
pub fn write_gif(path: &Path, frames: &[RgbImage], fps: u32) -> Result<()> {
    create_parent(path)?;
    let err = |source| Error::Image { path: path.display().to_string(), source };
    let file = std::fs::File::create(path).map_err(|source| Error::Io { path: path.display().to_string(), source })?;
    let mut encoder = GifEncoder::new_with_speed(std::io::BufWriter::new(file), 10);
    encoder.set_repeat(Repeat::Infinite).map_err(err)?;
    let delay = Delay::from_numer_denom_ms(1000, fps.max(1));
    for f in frames {
        let rgba: RgbaImage = image::DynamicImage::ImageRgb8(f.clone()).into_rgba8();
        encoder.encode_frame(Frame::from_parts(rgba, 0, 0, delay)).map_err(err)?;
    }
    Ok(())
}

fn create_parent(path: &Path) -> Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.display().to_string(), source })
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_and_gif_round_trip() {
        let dir = std::env::temp_dir().join(format!("nsr-output-{}", std::process::id()));
        let colors: Vec<Vec3> = (0..12).map(|k| Vec3::new(k as f32 / 11.0, 0.5, f32::NAN)).collect();
        let img = to_rgb8(&colors, 4, 3);
        assert_eq!(img.get_pixel(3, 2).0, [255, 128, 0]);
        write_png(&dir.join("a.png"), &img).unwrap();
        let back = image::open(dir.join("a.png")).unwrap().into_rgb8();
        assert_eq!(back, img);
        write_gif(&dir.join("sub/a.gif"), &[img.clone(), img], 10).unwrap();
        let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(
            std::fs::File::open(dir.join("sub/a.gif")).unwrap(),
        ))
        .unwrap();
        use image::AnimationDecoder;
        assert_eq!(decoder.into_frames().count(), 2);
        std::fs::remove_dir_all(dir).ok();
    }
}
