//! What a network sees of a point: the features of an optional hash grid (a learned table, the network's first
//! parameter), then the harmonic encoding (whose last three features are the coordinates themselves, which a
//! geometric initialisation reads).

use super::{Harmonic, HashGrid};
use nsr_autodiff::ndarray::{Array2, ArrayView2, s};
use nsr_autodiff::{Real, Var, concat};

/// Name of the hash grid's table among a network's parameters.
pub const TABLE_NAME: &str = "encoding.table";

/// A point's encoding: `[hash grid features, harmonic encoding]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PointEncoding {
    /// The harmonic part.
    pub harmonic: Harmonic,
    /// The hash grid, when there is one.
    pub hash: Option<HashGrid>,
}

impl PointEncoding {
    /// Features per point.
    pub fn width(&self) -> usize {
        self.hash.as_ref().map_or(0, HashGrid::width) + self.harmonic.width()
    }

    /// Parameters the encoding owns (the table), which come before the MLP's.
    pub fn params(&self) -> usize {
        usize::from(self.hash.is_some())
    }

    /// The encoding on a tape; `w` starts with the encoding's parameters ([`PointEncoding::params`]).
    pub fn encode_var<T: Real + 'static>(&self, w: &[Var<T>], x: &Var<T>) -> Var<T> {
        let harmonic = self.harmonic.encode_var(x);
        match &self.hash {
            None => harmonic,
            Some(grid) => concat(&[&grid.encode_var(&w[0], x), &harmonic], 1),
        }
    }

    /// The encoding without a tape; `values` starts with the encoding's parameters.
    pub fn encode(&self, values: &[Array2<f32>], x: ArrayView2<'_, f32>) -> Array2<f32> {
        let Some(grid) = &self.hash else { return self.harmonic.encode(x) };
        let mut out = Array2::zeros((x.nrows(), self.width()));
        grid.encode_into(values[0].view(), x, out.slice_mut(s![.., ..grid.width()]));
        self.harmonic.encode_into(x, out.slice_mut(s![.., grid.width()..]));
        out
    }
}
