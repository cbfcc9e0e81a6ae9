//! How to load a posed dataset: which file, the size the views are resampled to, the background, which views train.

use nalgebra::Matrix4;
use nsr_render::Camera;

use super::selection::check_counts;
use crate::data::DataErrorKind;

/// The most pixels one view may have, in the file or after resampling: 2^26 (8192 x 8192). An image header is
/// checked against it before decoding, so a hostile PNG claiming huge dimensions cannot make the loader allocate
/// gigabytes (at this limit a view's f32 RGBA copy is already 1 GiB).
pub const MAX_VIEW_PIXELS: u64 = 1 << 26;

/// How to load a NeRF-synthetic dataset folder (see [`crate::data::posed`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PosedOptions {
    /// Which `transforms_<split>.json` to read: `train` (the default), `test` or `val`.
    pub split: String,
    /// The size `[width, height]` every view is resampled to; the cameras keep the field of view.
    pub image_size: [usize; 2],
    /// The colour composited behind transparent pixels, each channel in [0, 1] (black by default, as the assignment).
    pub background: [f32; 3],
    /// Train on this many views, drawn once with `seed` from those not held out; `None` trains on all of them.
    pub num_views: Option<usize>,
    /// Hold out every K-th view of the file (indices 0, K, 2K, ...) for evaluation; `None` holds out none. The
    /// PyTorch reference's W4/W5 use K = 8 on the 80 lego views (views 0, 8, ..., 72 held out).
    pub holdout_every: Option<usize>,
    /// Seed of the `num_views` draw.
    pub seed: u64,
}

impl Default for PosedOptions {
    /// The `volsdf` config's data: the `train` split at 128x128 on black, every view, none held out.
    fn default() -> Self {
        Self {
            split: "train".into(),
            image_size: [128, 128],
            background: [0.0; 3],
            num_views: None,
            holdout_every: None,
            seed: 0,
        }
    }
}

impl PosedOptions {
    /// The file name of the split's transforms, `transforms_<split>.json`.
    pub fn transforms_file(&self) -> String {
        format!("transforms_{}.json", self.split)
    }

    /// The checks that need no file: the split's name, a size of at least one pixel and at most
    /// [`MAX_VIEW_PIXELS`], a background in [0, 1], and view counts that can leave something to train on.
    pub(crate) fn check(&self) -> Result<(), DataErrorKind> {
        let bad = |name, problem: String| Err(DataErrorKind::Option { name, problem });
        if !["train", "test", "val"].contains(&self.split.as_str()) {
            return bad("split", format!("expected train, test or val, got {:?}", self.split));
        }
        let [w, h] = self.image_size;
        if w == 0 || h == 0 {
            return bad("image_size", format!("expected [width, height] of at least 1x1, got {w}x{h}"));
        }
        if (w as u64).saturating_mul(h as u64) > MAX_VIEW_PIXELS {
            return bad("image_size", format!("expected at most {MAX_VIEW_PIXELS} pixels per view, got {w}x{h}"));
        }
        // The camera's own rule on sizes (sides up to 2^15), so that a size it would refuse is reported as this
        // option rather than against the first frame.
        Camera::from_nerf(&Matrix4::identity(), 1.0, w, h)
            .map_err(|e| DataErrorKind::Option { name: "image_size", problem: e.to_string() })?;
        if !self.background.iter().all(|c| (0.0..=1.0).contains(c)) {
            return bad("background", format!("expected channels in [0, 1], got {:?}", self.background));
        }
        check_counts(self.holdout_every, self.num_views)
    }
}
