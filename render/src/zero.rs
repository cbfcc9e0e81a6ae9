use nsr_sdf::Vec3;

/// Zeroes a slice of vectors as one memset (filling `Vec3` by element is 3 scalar stores each), for the
/// per-frame clears of normals and colours.
pub(crate) fn zero(v: &mut [Vec3]) {
    // SAFETY: nalgebra's `Vector3<f32>` is `repr(C)` over `[f32; 3]` (ArrayStorage), so a slice of n of them is
    // 3n contiguous f32, and all-zero bits are a valid f32.
    let flat = unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr().cast::<f32>(), v.len() * 3) };
    flat.fill(0.0);
}
