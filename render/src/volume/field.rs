//! The radiance-field trait: what the volume renderer asks of a scene, analytic or trained.
//!
//! A field maps sample points and view directions (`N x 3` each, tape variables on one tape) to a geometry value
//! (`N x 1`: a signed distance for VolSDF and NeuS, a raw density for NeRF) and a colour (`N x 3`, in `[0, 1]`).
//! A trained model implements [`RadianceField::eval`] in `train` by building its MLP on the points' tape with its
//! parameters as leaves there, so a loss on the composited colour differentiates back to them; `render` never sees
//! the model's type. The renderer's images only need values, through [`RadianceField::eval_values`], whose default
//! runs [`RadianceField::eval`] inside [`Tape::no_grad`] (so nothing is recorded) and which a model may override
//! with a faster path (a fused forward) that computes the same function.

use nsr_autodiff::ndarray::Array2;
use nsr_autodiff::{Real, Tape, Var};
use nsr_sdf::{Aabb, Vec3};
use std::rc::Rc;

/// A field's output at `N` points, on the points' tape.
pub struct FieldOutput<T: Real> {
    /// `N x 1`: the signed distance (or, for NeRF-style fields, the raw density before its activation).
    pub geometry: Var<T>,
    /// `N x 3`: linear RGB in `[0, 1]`.
    pub colour: Var<T>,
}

/// A field's output as plain arrays (no tape), for rendering.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldValues<T> {
    /// `N x 1`, as [`FieldOutput::geometry`].
    pub geometry: Array2<T>,
    /// `N x 3`, as [`FieldOutput::colour`].
    pub colour: Array2<T>,
}

/// A scene the volume renderer can sample: geometry and colour at points seen from directions.
///
/// No `Send`/`Sync` bound: a model bound to one training tape holds `Rc`s. The image renderer needs `Sync` and
/// evaluates through [`RadianceField::eval_values`] on tapes of its own.
pub trait RadianceField<T: Real> {
    /// Geometry and colour at `points` seen along unit `dirs` (both `N x 3`, on one tape). Both outputs must
    /// have `N` rows; they are differentiable wherever the field's own parameters are tracked.
    fn eval(&self, points: &Var<T>, dirs: &Var<T>) -> FieldOutput<T>;

    /// The same values without recording anything. The default runs [`RadianceField::eval`] on a fresh tape with
    /// recording off; override it with a faster evaluation of the same function.
    fn eval_values(&self, points: Array2<T>, dirs: Array2<T>) -> FieldValues<T> {
        let tape = Tape::new();
        tape.no_grad(|| {
            let out = self.eval(&tape.constant(points), &tape.constant(dirs));
            FieldValues { geometry: into_array(out.geometry), colour: into_array(out.colour) }
        })
    }

    /// [`RadianceField::eval_values`] where only some rows' colours are needed: `needs_colour` is handed the
    /// geometry (`N x 1`), once, and says which rows' colours the caller will read (it keeps a per-ray budget, so
    /// an implementation calls it exactly once, before returning); the others may hold any finite value.
    /// The image renderer needs no colour where a sample's weight is negligible, and a field whose colour comes
    /// from a head of its own can then run that head on the rows asked for only. The default evaluates everything.
    fn eval_values_where(
        &self,
        points: Array2<T>,
        dirs: Array2<T>,
        needs_colour: &mut dyn FnMut(&Array2<T>) -> Vec<bool>,
    ) -> FieldValues<T> {
        let values = self.eval_values(points, dirs);
        needs_colour(&values.geometry);
        values
    }

    /// A box outside which the field has no density worth rendering: the image renderer gives rays that miss it
    /// the background without evaluating the field. The default, an infinite box, skips nothing.
    fn bounds(&self) -> Aabb {
        Aabb::infinite()
    }

    /// How far from `p` (in any direction) the field's density is known to be negligible: the image renderer skips
    /// the samples of a ray within this distance past `p` without evaluating them, as if they had no optical depth.
    /// What negligible means is the field's to say (e.g. less than the renderer's termination threshold of
    /// optical depth per sample, from a distance bound and the density's margin). The default, 0, skips nothing.
    fn clearance(&self, p: Vec3) -> f32 {
        let _ = p;
        0.0
    }

    /// Unit surface normals (`N x 3`) at `points`, where the field knows them cheaply; the image renderer then
    /// composites them like colours. `None` (the default) leaves normals to the caller: a trained model can take
    /// them from the gradient of its geometry with [`nsr_autodiff::grad`].
    fn normals(&self, points: &Array2<T>) -> Option<Array2<T>> {
        let _ = points;
        None
    }
}

impl<T: Real, F: RadianceField<T> + ?Sized> RadianceField<T> for &F {
    fn eval(&self, points: &Var<T>, dirs: &Var<T>) -> FieldOutput<T> {
        (**self).eval(points, dirs)
    }
    fn eval_values(&self, points: Array2<T>, dirs: Array2<T>) -> FieldValues<T> {
        (**self).eval_values(points, dirs)
    }
    fn eval_values_where(
        &self,
        points: Array2<T>,
        dirs: Array2<T>,
        needs_colour: &mut dyn FnMut(&Array2<T>) -> Vec<bool>,
    ) -> FieldValues<T> {
        (**self).eval_values_where(points, dirs, needs_colour)
    }
    fn bounds(&self) -> Aabb {
        (**self).bounds()
    }
    fn clearance(&self, p: Vec3) -> f32 {
        (**self).clearance(p)
    }
    fn normals(&self, points: &Array2<T>) -> Option<Array2<T>> {
        (**self).normals(points)
    }
}

/// The value of a variable, moved out when nothing else shares it (no copy for fresh op outputs).
pub(crate) fn into_array<T: Real>(v: Var<T>) -> Array2<T> {
    let rc = v.value_rc();
    drop(v);
    Rc::try_unwrap(rc).unwrap_or_else(|rc| (*rc).clone())
}
