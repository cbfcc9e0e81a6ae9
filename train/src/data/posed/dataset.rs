//! A loaded posed dataset: one camera and one resampled image per view, split into training and held-out views,
//! and the seeded ray batches a training step draws from the training views.

use std::path::{Path, PathBuf};

use nsr_render::Camera;
use rand::Rng;
use rayon::prelude::*;

use super::transforms::{self, FilePaths};
use super::{PosedOptions, RayBatch, ViewSelection, images};
use crate::data::{DataErrorKind, Result};

/// One view: where it is in the file, its camera at the target size and its image.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedView {
    file_index: usize,
    path: PathBuf,
    camera: Camera,
    rgb: Vec<f32>,
    alpha: Vec<f32>,
}

impl PosedView {
    /// Its position in the file's `frames`.
    pub fn file_index(&self) -> usize {
        self.file_index
    }

    /// The image file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its camera, `Camera::from_nerf` at the target size (the field of view of the file).
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Its colours composited onto the background: `width * height * 3` values in [0, 1], row-major from the
    /// top-left pixel (the layout [`crate::eval::psnr`] compares).
    pub fn image(&self) -> &[f32] {
        &self.rgb
    }

    /// Its opacity per pixel in [0, 1], row-major (all 1 for an RGB file): a foreground mask for losses that use one.
    pub fn alpha(&self) -> &[f32] {
        &self.alpha
    }

    /// Every ray of the view in pixel order (`j * width + i`), with the view's colours: for evaluation renders.
    pub fn rays(&self) -> RayBatch {
        RayBatch::gather((0..self.camera.pixels()).map(|pixel| (self, pixel)))
    }
}

/// A NeRF-synthetic dataset folder loaded at one image size: the training views and the held-out views.
#[derive(Clone, Debug, PartialEq)]
pub struct PosedDataset {
    json: PathBuf,
    camera_angle_x: f32,
    frames: usize,
    image_size: [usize; 2],
    selection: ViewSelection,
    train: Vec<PosedView>,
    held_out: Vec<PosedView>,
}

impl PosedDataset {
    /// Read `dir/transforms_<split>.json` and the images of the views it selects, resampled to
    /// `options.image_size` and composited onto `options.background`; views are decoded in parallel.
    ///
    /// Everything but the image data is checked before any image is decoded: the options, the JSON, every pose
    /// and camera, and every listed image's header (present, at most [`super::MAX_VIEW_PIXELS`] pixels, all one
    /// size), even for views not selected. Errors name the file (the JSON, or the image) and the problem in one
    /// line; of several bad files, the first in the JSON's order is named.
    pub fn load(dir: &Path, options: &PosedOptions) -> Result<Self> {
        let json = dir.join(options.transforms_file());
        let at_json = |kind: DataErrorKind| kind.at(&json);
        options.check().map_err(at_json)?;
        let bytes = std::fs::read(&json).map_err(|e| at_json(e.into()))?;
        let transforms = transforms::parse(&bytes, FilePaths::Required).map_err(at_json)?;
        let frames = transforms.frames.len();
        let selection =
            ViewSelection::new(frames, options.holdout_every, options.num_views, options.seed).map_err(at_json)?;

        // Headers of every listed image, in parallel but reported in file order, so that the first bad file is
        // the one named whatever the thread count.
        let headers = transforms
            .frames
            .par_iter()
            .enumerate()
            .map(|(i, frame)| {
                let path = images::locate(dir, &frame.file_path, i, &json)?;
                let size = images::header_size(&path).map_err(|k| k.at(&path))?;
                Ok((path, size))
            })
            .collect::<Vec<Result<_>>>()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let (first, first_size) = &headers[0];
        if let Some((path, size)) = headers.iter().find(|(_, size)| size != first_size) {
            let kind = DataErrorKind::ImageSize {
                width: size.0,
                height: size.1,
                first: first.clone(),
                first_width: first_size.0,
                first_height: first_size.1,
            };
            return Err(kind.at(path));
        }

        let mut used: Vec<usize> = selection.train.iter().chain(&selection.held_out).copied().collect();
        used.sort_unstable();
        let [width, height] = options.image_size;
        let cameras =
            used.iter().map(|&i| transforms.camera(i, width, height).map_err(at_json)).collect::<Result<Vec<_>>>()?;
        let views = used
            .par_iter()
            .zip(cameras)
            .map(|(&i, camera)| {
                let (path, size) = &headers[i];
                let pixels =
                    images::load(path, *size, options.image_size, options.background).map_err(|k| k.at(path))?;
                Ok(PosedView { file_index: i, path: path.clone(), camera, rgb: pixels.rgb, alpha: pixels.alpha })
            })
            .collect::<Vec<Result<_>>>()
            .into_iter()
            .collect::<Result<Vec<_>>>()?;
        let (train, held_out) = views.into_iter().partition(|v| selection.train.binary_search(&v.file_index).is_ok());
        Ok(Self {
            json,
            camera_angle_x: transforms.camera_angle_x,
            frames,
            image_size: options.image_size,
            selection,
            train,
            held_out,
        })
    }

    /// The `transforms_<split>.json` it was read from.
    pub fn json_path(&self) -> &Path {
        &self.json
    }

    /// The horizontal field of view in radians, as in the file.
    pub fn camera_angle_x(&self) -> f32 {
        self.camera_angle_x
    }

    /// How many frames the file lists (trained on, held out or neither).
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// The size every view was resampled to, `[width, height]`.
    pub fn image_size(&self) -> [usize; 2] {
        self.image_size
    }

    /// Which file indices train and which are held out (serialisable, for a run's summary).
    pub fn selection(&self) -> &ViewSelection {
        &self.selection
    }

    /// The training views, in file order.
    pub fn train_views(&self) -> &[PosedView] {
        &self.train
    }

    /// The held-out views, in file order (empty without `holdout_every`).
    pub fn held_out_views(&self) -> &[PosedView] {
        &self.held_out
    }

    /// The training or held-out view at file index `file_index`, if it was loaded.
    pub fn view(&self, file_index: usize) -> Option<&PosedView> {
        self.train.iter().chain(&self.held_out).find(|v| v.file_index == file_index)
    }

    /// `n` rays drawn uniformly, with replacement, from all pixels of all training views (every view has the same
    /// size, so each view is equally likely). The same generator state gives the same batch.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, n: usize) -> RayBatch {
        let per_view = self.image_size[0] * self.image_size[1];
        let total = self.train.len() * per_view;
        let picks: Vec<usize> = (0..n).map(|_| rng.random_range(0..total)).collect();
        RayBatch::gather(picks.iter().map(|&u| (&self.train[u / per_view], u % per_view)))
    }
}
