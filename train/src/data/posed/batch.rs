//! A batch of camera rays with the colours they should render to: what an image-training step consumes.

use nsr_autodiff::ndarray::Array2;

use super::PosedView;

/// Rays through pixel centres (SPEC section 2) and their target colours, one row per ray.
#[derive(Clone, Debug, PartialEq)]
pub struct RayBatch {
    /// Ray origins (the camera centres), `N x 3`.
    pub origins: Array2<f32>,
    /// Unit ray directions, `N x 3`.
    pub directions: Array2<f32>,
    /// Target colours composited onto the background, `N x 3`, in [0, 1].
    pub colors: Array2<f32>,
    /// The file index (position in `frames`) of each ray's view.
    pub views: Vec<usize>,
    /// Each ray's pixel in its view, `j * width + i` (column `i` from the left, row `j` from the top).
    pub pixels: Vec<usize>,
}

impl RayBatch {
    /// The rays of the given (view, pixel) pairs, in order.
    pub(crate) fn gather<'a>(picks: impl ExactSizeIterator<Item = (&'a PosedView, usize)>) -> Self {
        let n = picks.len();
        let (mut origins, mut directions, mut colors) =
            (Array2::zeros((n, 3)), Array2::zeros((n, 3)), Array2::zeros((n, 3)));
        let (mut views, mut pixels) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for (row, (view, pixel)) in picks.enumerate() {
            let cam = view.camera();
            let ray = cam.ray(pixel % cam.width, pixel / cam.width);
            let rgb = &view.image()[3 * pixel..3 * pixel + 3];
            for k in 0..3 {
                origins[(row, k)] = ray.origin[k];
                directions[(row, k)] = ray.dir[k];
                colors[(row, k)] = rgb[k];
            }
            views.push(view.file_index());
            pixels.push(pixel);
        }
        Self { origins, directions, colors, views, pixels }
    }

    /// Number of rays.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    /// True for a batch of no rays.
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }
}
