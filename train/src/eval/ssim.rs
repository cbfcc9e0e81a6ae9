use super::{EvalError, Result};

/// Side of the Gaussian window: `2 r + 1` with `r = int(3.5 sigma + 0.5) = 5`, the 11 taps of Wang et al. (2004)
/// and of `scipy.ndimage.gaussian_filter(sigma=1.5, truncate=3.5)`, which scikit-image uses.
pub const SSIM_WINDOW: usize = 11;

/// The window's standard deviation in pixels.
const SIGMA: f64 = 1.5;
/// `C1 = (K1 L)^2` and `C2 = (K2 L)^2` with `K1 = 0.01`, `K2 = 0.03` and data range `L = 1`.
const C1: f64 = 0.01 * 0.01;
const C2: f64 = 0.03 * 0.03;

/// Structural similarity (Wang et al. 2004) of `image` against `reference`, RGB images of `width x height` pixels
/// with values in [0, 1], row-major and interleaved (`3 (j width + i) + channel`, the layout of
/// [`crate::data::posed::PosedView::image`]).
///
/// Per channel, local means, variances and the covariance are Gaussian-weighted (11 x 11, sigma 1.5, normalised
/// to sum 1; population, not sample, moments), `SSIM = (2 mu_x mu_y + C1)(2 s_xy + C2) / ((mu_x^2 + mu_y^2 + C1)
/// (s_x^2 + s_y^2 + C2))` is averaged over the pixels whose window lies inside the image (no padding), and the
/// three channels' means are averaged. This is `skimage.metrics.structural_similarity(a, b, channel_axis=2,
/// data_range=1, gaussian_weights=True, sigma=1.5, use_sample_covariance=False)`, which filters the whole image
/// with reflected borders and then crops the same 5-pixel strip. Sums are in f64.
///
/// Identical images give 1. Errors: lengths that differ from each other or from `3 width height`, an empty
/// image, a non-finite value, or a side shorter than [`SSIM_WINDOW`].
pub fn ssim(image: &[f32], reference: &[f32], width: usize, height: usize) -> Result<f64> {
    if image.len() != reference.len() {
        return Err(EvalError::Length { what: "ssim images", a: image.len(), b: reference.len() });
    }
    if image.is_empty() || width == 0 || height == 0 {
        return Err(EvalError::Empty("ssim image"));
    }
    if image.len() != 3 * width * height {
        return Err(EvalError::Length {
            what: "ssim image and 3 x width x height",
            a: image.len(),
            b: 3 * width * height,
        });
    }
    for (what, v) in [("image", image), ("reference", reference)] {
        if let Some(index) = v.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFinite { what, index });
        }
    }
    if width < SSIM_WINDOW || height < SSIM_WINDOW {
        return Err(EvalError::TooSmall { width, height, window: SSIM_WINDOW });
    }
    let taps = window();
    let mean: f64 = (0..3)
        .map(|c| {
            let plane = |v: &[f32]| v.iter().skip(c).step_by(3).map(|&x| x as f64).collect::<Vec<f64>>();
            channel(&plane(image), &plane(reference), width, height, &taps)
        })
        .sum::<f64>()
        / 3.0;
    Ok(mean)
}

/// The normalised 1-d Gaussian taps, `exp(-x^2 / (2 sigma^2))` for `x = -5..=5` over their sum.
fn window() -> [f64; SSIM_WINDOW] {
    let r = (SSIM_WINDOW / 2) as f64;
    let mut w = [0.0; SSIM_WINDOW];
    for (k, v) in w.iter_mut().enumerate() {
        let x = k as f64 - r;
        *v = (-0.5 * x * x / (SIGMA * SIGMA)).exp();
    }
    let sum: f64 = w.iter().sum();
    w.map(|v| v / sum)
}

/// Mean SSIM of one channel over the valid region.
fn channel(x: &[f64], y: &[f64], width: usize, height: usize, taps: &[f64; SSIM_WINDOW]) -> f64 {
    // The five moments' images x, y, x^2, y^2, x y, filtered separably: rows first (valid columns only), then
    // columns (valid rows only).
    let products: [Vec<f64>; 5] = [
        x.to_vec(),
        y.to_vec(),
        x.iter().map(|v| v * v).collect(),
        y.iter().map(|v| v * v).collect(),
        x.iter().zip(y).map(|(a, b)| a * b).collect(),
    ];
    let (vw, vh) = (width - SSIM_WINDOW + 1, height - SSIM_WINDOW + 1);
    let filtered: Vec<Vec<f64>> = products
        .iter()
        .map(|p| {
            let mut rows = vec![0.0; vw * height];
            for j in 0..height {
                for i in 0..vw {
                    rows[j * vw + i] = (0..SSIM_WINDOW).map(|k| taps[k] * p[j * width + i + k]).sum();
                }
            }
            let mut out = vec![0.0; vw * vh];
            for j in 0..vh {
                for i in 0..vw {
                    out[j * vw + i] = (0..SSIM_WINDOW).map(|k| taps[k] * rows[(j + k) * vw + i]).sum();
                }
            }
            out
        })
        .collect();
    let [mx, my, mxx, myy, mxy] = [0, 1, 2, 3, 4].map(|k| &filtered[k]);
    let sum: f64 = (0..vw * vh)
        .map(|p| {
            let (ux, uy) = (mx[p], my[p]);
            let (vx, vy, vxy) = (mxx[p] - ux * ux, myy[p] - uy * uy, mxy[p] - ux * uy);
            ((2.0 * ux * uy + C1) * (2.0 * vxy + C2)) / ((ux * ux + uy * uy + C1) * (vx + vy + C2))
        })
        .sum();
    sum / (vw * vh) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taps_are_scipys_eleven() {
        let w = window();
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert_eq!(w[0], w[10]);
        // exp(-25 / 4.5) relative to the centre tap.
        assert!((w[0] / w[5] - (-25.0f64 / 4.5).exp()).abs() < 1e-15);
    }

    #[test]
    fn identical_images_score_one() {
        let a: Vec<f32> = (0..3 * 13 * 12).map(|k| ((k * 37) % 101) as f32 / 100.0).collect();
        assert!((ssim(&a, &a, 13, 12).unwrap() - 1.0).abs() < 1e-12);
        // A constant image against itself: both variances and the covariance vanish, C1 and C2 keep it at 1.
        let c = vec![0.4f32; 3 * 11 * 11];
        assert_eq!(ssim(&c, &c, 11, 11).unwrap(), 1.0);
    }

    #[test]
    fn bad_inputs() {
        let a = vec![0.5f32; 3 * 12 * 12];
        assert!(matches!(ssim(&a, &a[..3], 12, 12), Err(EvalError::Length { .. })));
        assert!(matches!(ssim(&a, &a, 12, 11), Err(EvalError::Length { .. })));
        assert!(matches!(ssim(&[], &[], 0, 0), Err(EvalError::Empty(_))));
        let mut nan = a.clone();
        nan[7] = f32::NAN;
        assert!(matches!(ssim(&a, &nan, 12, 12), Err(EvalError::NonFinite { what: "reference", index: 7 })));
        let small = vec![0.5f32; 3 * 10 * 40];
        let e = ssim(&small, &small, 10, 40).unwrap_err();
        assert!(matches!(e, EvalError::TooSmall { width: 10, height: 40, window: 11 }));
        assert_eq!(e.to_string(), "ssim needs images of at least 11x11 pixels (its window), got 10x40");
    }
}
