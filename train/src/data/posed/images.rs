//! A view's image: found from the frame's `file_path`, its header checked, decoded, resampled to the target size on
//! premultiplied alpha and composited onto the background.
//!
//! Resampling straight (unpremultiplied) RGBA would let the colour stored under fully transparent pixels, which
//! renderers leave as garbage, bleed into the silhouette as a fringe; premultiplying first weights every colour by
//! its coverage, which is what a camera at the lower resolution would have seen. Values are filtered as stored in
//! the file (no sRGB decoding): the space the renders are compared in (PSNR on [0, 1] RGB, SPEC section 4).

use std::fs::File;
use std::io::BufReader;
use std::path::{Component, Path, PathBuf};

use image::imageops::{self, FilterType};
use image::{ImageReader, Limits, Rgba32FImage};

use super::options::MAX_VIEW_PIXELS;
use crate::data::{DataError, DataErrorKind};

/// Where frame `frame`'s image is: `dir/file_path` as written, else with `.png` appended (the NeRF-synthetic files
/// omit the extension). The error names the path as written.
pub(crate) fn locate(dir: &Path, file_path: &str, frame: usize, json: &Path) -> Result<PathBuf, DataError> {
    // Drop `.` components so that `./train/r_1` names `dir/train/r_1` in messages.
    let relative: PathBuf = Path::new(file_path).components().filter(|c| *c != Component::CurDir).collect();
    let given = dir.join(relative);
    if given.is_file() {
        return Ok(given);
    }
    let mut with_png = given.clone().into_os_string();
    with_png.push(".png");
    let with_png = PathBuf::from(with_png);
    if with_png.is_file() {
        return Ok(with_png);
    }
    Err(DataErrorKind::ImageNotFound { frame, json: json.to_path_buf() }.at(&given))
}

/// The most pixels one byte of a compressed image can stand for: LZW (GIF) at its best, a 12-bit code for a run of
/// 4096 pixels, is ~2730; deflate (PNG) is at most 1032 bytes out per byte in, and a pixel is at least one byte.
const MAX_PIXELS_PER_FILE_BYTE: u64 = 4096;

/// The image's size from its header alone, refused when it claims more than [`MAX_VIEW_PIXELS`] pixels or more
/// than a file of its length could hold, so a header that lies cannot make the decoder allocate for it.
pub(crate) fn header_size(path: &Path) -> Result<(u32, u32), DataErrorKind> {
    let (width, height) = reader(path)?.into_dimensions().map_err(|e| DataErrorKind::Image(e.to_string()))?;
    let (w, h) = (width as u64, height as u64);
    if w * h > MAX_VIEW_PIXELS {
        return Err(DataErrorKind::ImageTooLarge { width: w, height: h, limit: MAX_VIEW_PIXELS });
    }
    let file_len = std::fs::metadata(path)?.len();
    if w * h > file_len.saturating_mul(MAX_PIXELS_PER_FILE_BYTE) {
        return Err(DataErrorKind::ImageLargerThanFile { width: w, height: h, file_len });
    }
    Ok((width, height))
}

/// A view's pixels at the target size, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ViewPixels {
    /// Composited colour, 3 values per pixel, each in [0, 1].
    pub rgb: Vec<f32>,
    /// Opacity per pixel in [0, 1] (1 for an RGB file).
    pub alpha: Vec<f32>,
}

/// Decode the image at `path`, which its header said is `size` (`header_size`), and resample and composite it.
/// The decoder is held to that size, so a file replaced since the header was read cannot allocate more.
pub(crate) fn load(
    path: &Path,
    size: (u32, u32),
    target: [usize; 2],
    background: [f32; 3],
) -> Result<ViewPixels, DataErrorKind> {
    let mut reader = reader(path)?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(size.0);
    limits.max_image_height = Some(size.1);
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| DataErrorKind::Image(e.to_string()))?;
    if decoded.width() != size.0 || decoded.height() != size.1 {
        let problem =
            format!("decoded as {}x{}, its header said {}x{}", decoded.width(), decoded.height(), size.0, size.1);
        return Err(DataErrorKind::Image(problem));
    }
    // Gray, RGB and 16-bit files all become f32 RGBA scaled to [0, 1]; a file without alpha is opaque.
    Ok(resample_composite(decoded.into_rgba32f(), target, background))
}

fn reader(path: &Path) -> Result<ImageReader<BufReader<File>>, DataErrorKind> {
    Ok(ImageReader::new(BufReader::new(File::open(path)?)).with_guessed_format()?)
}

/// Premultiply straight-alpha `rgba`, resample it to `target` with Lanczos3 (skipped, so bit-exact, when the size
/// already matches), then composite: `rgb_premultiplied + (1 - a) background`, clamped to [0, 1].
pub(crate) fn resample_composite(mut rgba: Rgba32FImage, target: [usize; 2], background: [f32; 3]) -> ViewPixels {
    for p in rgba.pixels_mut() {
        let a = p[3];
        (0..3).for_each(|k| p[k] *= a);
    }
    let [w, h] = target.map(|s| u32::try_from(s).expect("target size checked against MAX_VIEW_PIXELS"));
    if rgba.dimensions() != (w, h) {
        // Lanczos3, as the shared lego was downscaled; `resize` clamps its result to [0, 1] per channel, so the
        // filter's ringing cannot produce negative alpha.
        rgba = imageops::resize(&rgba, w, h, FilterType::Lanczos3);
    }
    let pixels = rgba.pixels().len();
    let (mut rgb, mut alpha) = (Vec::with_capacity(3 * pixels), Vec::with_capacity(pixels));
    for p in rgba.pixels() {
        let a = p[3].clamp(0.0, 1.0);
        rgb.extend((0..3).map(|k| (p[k] + (1.0 - a) * background[k]).clamp(0.0, 1.0)));
        alpha.push(a);
    }
    ViewPixels { rgb, alpha }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    #[test]
    fn lanczos_ringing_stays_in_the_unit_range() {
        // A hard edge from transparent to opaque white: Lanczos3 overshoots on both sides of it (its lobes are
        // negative), so without the clamps alpha would leave [0, 1] and white on white would exceed 1.
        let img = Rgba32FImage::from_fn(12, 3, |x, _| if x < 6 { Rgba([0.0; 4]) } else { Rgba([1.0; 4]) });
        for target in [[29, 3], [5, 2]] {
            for background in [[0.0; 3], [1.0; 3]] {
                let out = resample_composite(img.clone(), target, background);
                assert!(out.rgb.iter().chain(&out.alpha).all(|v| (0.0..=1.0).contains(v)), "{target:?}: {out:?}");
                assert!(out.alpha.iter().any(|&a| a > 0.0 && a < 1.0), "the edge is filtered, not copied");
            }
        }
    }
}
