//! Operations that combine or move fields, generic over any [`crate::Sdf`] (including
//! `Box<dyn Sdf>`), each propagating bounds and the Lipschitz bound. [`SdfExt`] chains them.

mod difference;
mod ext;
mod intersection;
mod rotate;
mod scale;
mod smooth_union;
mod translate;
mod union;

pub use difference::Difference;
pub use ext::SdfExt;
pub use intersection::Intersection;
pub use rotate::Rotate;
pub use scale::Scale;
pub use smooth_union::SmoothUnion;
pub use translate::Translate;
pub use union::Union;
