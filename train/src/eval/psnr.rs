use super::{EvalError, Result};

/// Lowest mean squared error counted: identical images score 10 log10(1 / 1e-10) = 100 dB
/// rather than infinity, so averages over views stay finite.
pub const MSE_FLOOR: f64 = 1e-10;

/// Peak signal-to-noise ratio in dB of `image` against `reference`, both RGB values in [0, 1]
/// (peak 1) over all pixels: `10 log10(1 / MSE)`.
pub fn psnr(image: &[f32], reference: &[f32]) -> Result<f64> {
    if image.len() != reference.len() {
        return Err(EvalError::Length { what: "psnr images", a: image.len(), b: reference.len() });
    }
    if image.is_empty() {
        return Err(EvalError::Empty("psnr image"));
    }
    for (what, v) in [("image", image), ("reference", reference)] {
        if let Some(index) = v.iter().position(|x| !x.is_finite()) {
            return Err(EvalError::NonFinite { what, index });
        }
    }
    let se: f64 = image.iter().zip(reference).map(|(&a, &b)| (a as f64 - b as f64).powi(2)).sum();
    Ok(-10.0 * (se / image.len() as f64).max(MSE_FLOOR).log10())
}

/// PSNR averaged over views (SPEC section 4), each an `(image, reference)` pair.
pub fn mean_psnr<'a>(views: impl IntoIterator<Item = (&'a [f32], &'a [f32])>) -> Result<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (a, b) in views {
        sum += psnr(a, b)?;
        n += 1;
    }
    if n == 0 {
        return Err(EvalError::Empty("psnr view list"));
    }
    Ok(sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        // MSE 0.01 -> 20 dB; every value off by 0.5 -> MSE 0.25 -> 10 log10(4) ~ 6.02 dB.
        assert!((psnr(&[0.0; 12], &[0.1; 12]).unwrap() - 20.0).abs() < 1e-5);
        assert!((psnr(&[1.0, 0.0], &[0.5, 0.5]).unwrap() - 10.0 * 4f64.log10()).abs() < 1e-9);
        assert_eq!(psnr(&[0.3; 3], &[0.3; 3]).unwrap(), 100.0);
        let v = mean_psnr([(&[0.0f32; 3][..], &[0.1f32; 3][..]), (&[0.3f32; 3][..], &[0.3f32; 3][..])]).unwrap();
        assert!((v - 60.0).abs() < 1e-5);
    }

    #[test]
    fn bad_inputs() {
        assert!(matches!(psnr(&[0.0; 3], &[0.0; 6]), Err(EvalError::Length { .. })));
        assert!(matches!(psnr(&[], &[]), Err(EvalError::Empty(_))));
        assert!(matches!(psnr(&[f32::NAN], &[0.0]), Err(EvalError::NonFinite { what: "image", index: 0 })));
        assert!(matches!(mean_psnr(std::iter::empty()), Err(EvalError::Empty(_))));
    }
}
