//! Operations that combine or move fields, generic over any [`crate::Sdf`] (including
//! `Box<dyn Sdf>`), each propagating bounds and the Lipschitz bound. [`SdfExt`] chains them.
//!
//! | operation | field | Lipschitz | bounds |
//! |---|---|---|---|
//! | [`Union`] `min(a, b)` | exact outside for exact operands, bound inside | `max(L_a, L_b)` | union |
//! | [`Intersection`] `max(a, b)` | bound | `max(L_a, L_b)` | intersection |
//! | [`Difference`] `max(a, -b)` | bound | `max(L_a, L_b)` | those of `a` |
//! | [`SmoothUnion`] (polynomial, width k) | bound, `min - k/4 <= d <= min` | `max(L_a, L_b)` | operands' at level `k/4` |
//! | [`Translate`], [`Rotate`], [`Scale`] `s f(p / s)` | as exact as the operand | `L` | moved / rotated corners / scaled |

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
