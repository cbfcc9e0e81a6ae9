//! The stretch of a line inside a convex solid, and the two ways its ends are found: a slab's pair of planes and
//! a quadric's roots. A convex solid meets a line in one interval, so an intersection of solids is the overlap of
//! their spans, and a convex solid made as a union of parts (a capsule, a rounded box) spans their hull.

use super::Vec3d;

/// The parameters `t` where `o + t d` lies in a solid: `[enter, exit]`, possibly unbounded, empty when
/// `enter > exit`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Span {
    pub enter: f64,
    pub exit: f64,
}

impl Span {
    /// The whole line.
    pub const ALL: Span = Span { enter: f64::NEG_INFINITY, exit: f64::INFINITY };
    /// None of it.
    pub const EMPTY: Span = Span { enter: f64::INFINITY, exit: f64::NEG_INFINITY };

    /// Empty, or not a span at all (NaN ends, from a NaN ray).
    pub fn is_empty(self) -> bool {
        self.enter > self.exit || self.enter.is_nan() || self.exit.is_nan()
    }

    /// The part in both solids (none when either is empty or NaN, which `f64::max` alone would drop).
    pub fn and(self, other: Span) -> Span {
        if self.is_empty() || other.is_empty() {
            return Span::EMPTY;
        }
        Span { enter: self.enter.max(other.enter), exit: self.exit.min(other.exit) }
    }

    /// The smallest span holding both: their union when they overlap, as the parts of a convex solid do.
    pub fn hull(self, other: Span) -> Span {
        match (self.is_empty(), other.is_empty()) {
            (true, _) => other,
            (_, true) => self,
            _ => Span { enter: self.enter.min(other.enter), exit: self.exit.max(other.exit) },
        }
    }

    /// Where `lo <= n . p <= hi`, given `on = n . o` and `dn = n . d`; a line parallel to the planes is in the
    /// slab everywhere or nowhere. Either bound may be infinite (a half-space).
    pub fn slab(on: f64, dn: f64, lo: f64, hi: f64) -> Span {
        if dn == 0.0 {
            return if lo <= on && on <= hi { Span::ALL } else { Span::EMPTY };
        }
        let (t0, t1) = ((lo - on) / dn, (hi - on) / dn);
        Span { enter: t0.min(t1), exit: t0.max(t1) }
    }

    /// Where `q(t) = a t^2 + 2 b t + c <= 0` for `a >= 0` (a ball's or a tube's quadric): between the roots, or,
    /// with `a = 0`, on one side of the root of `2 b t + c` (everywhere or nowhere if that is constant too).
    pub fn quadric(a: f64, b: f64, c: f64) -> Span {
        debug_assert!(a >= 0.0 || a.is_nan(), "quadric: a = {a} < 0 is no solid's span");
        if a == 0.0 {
            // `2 b t + c <= 0`: a half-line, or the whole line or none when `b = 0`.
            return Span::slab(c, 2.0 * b, f64::NEG_INFINITY, 0.0);
        }
        match roots(a, b, c, b * b - a * c) {
            Some((lo, hi)) => Span { enter: lo, exit: hi },
            None => Span::EMPTY,
        }
    }

    /// Where `|w + t d - center| <= radius`, for the line `(w, d)`.
    pub fn ball(w: Vec3d, d: Vec3d, center: Vec3d, radius: f64) -> Span {
        let w = w - center;
        Span::quadric(d.dot(&d), w.dot(&d), w.dot(&w) - radius * radius)
    }

    /// Where the line `(w, d)` is within `radius` of the axis through `point` along the unit `axis`: an
    /// infinite cylinder.
    pub fn tube(w: Vec3d, d: Vec3d, point: Vec3d, axis: Vec3d, radius: f64) -> Span {
        let w = w - point;
        let (w, d) = (w - axis * w.dot(&axis), d - axis * d.dot(&axis));
        Span::quadric(d.dot(&d), w.dot(&d), w.dot(&w) - radius * radius)
    }
}

/// The roots `lo <= hi` of `a t^2 + 2 b t + c` (`a != 0`) given its discriminant `disc = b^2 - a c`, none when it
/// is negative; computed without cancellation (`h` has the sign of `-b`, so neither root subtracts).
pub(crate) fn roots(a: f64, b: f64, c: f64, disc: f64) -> Option<(f64, f64)> {
    if disc < 0.0 || disc.is_nan() {
        return None;
    }
    let h = -(b + disc.sqrt().copysign(b));
    let (r0, r1) = if h == 0.0 { (0.0, 0.0) } else { (h / a, c / h) };
    Some((r0.min(r1), r0.max(r1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn span(enter: f64, exit: f64) -> Span {
        Span { enter, exit }
    }

    #[test]
    fn overlaps_and_hulls_of_spans() {
        assert_eq!(span(0.0, 2.0).and(span(1.0, 3.0)), span(1.0, 2.0));
        assert!(span(0.0, 1.0).and(span(2.0, 3.0)).is_empty());
        assert_eq!(span(0.0, 2.0).hull(span(1.0, 3.0)), span(0.0, 3.0));
        assert_eq!(Span::EMPTY.hull(span(1.0, 3.0)), span(1.0, 3.0));
        assert_eq!(span(1.0, 3.0).hull(Span::EMPTY), span(1.0, 3.0));
        assert!(Span::EMPTY.is_empty() && !Span::ALL.is_empty());
    }

    #[test]
    fn slabs_of_crossing_parallel_and_half_infinite_lines() {
        assert_eq!(Span::slab(-3.0, 1.0, -1.0, 1.0), span(2.0, 4.0));
        assert_eq!(Span::slab(3.0, -2.0, -1.0, 1.0), span(1.0, 2.0));
        assert_eq!(Span::slab(0.5, 0.0, -1.0, 1.0), Span::ALL);
        assert!(Span::slab(1.5, 0.0, -1.0, 1.0).is_empty());
        assert_eq!(Span::slab(0.0, 1.0, f64::NEG_INFINITY, 2.0), span(f64::NEG_INFINITY, 2.0));
    }

    #[test]
    fn quadric_spans_of_two_one_and_no_roots() {
        // t^2 - 4 t + 3 = (t - 1)(t - 3): inside between the roots.
        assert_eq!(Span::quadric(1.0, -2.0, 3.0), span(1.0, 3.0));
        // Tangent: (t - 2)^2.
        assert_eq!(Span::quadric(1.0, -2.0, 4.0), span(2.0, 2.0));
        // No real root, outside; a line along a cylinder's axis: a = b = 0, inside everywhere or nowhere.
        assert!(Span::quadric(1.0, 0.0, 1.0).is_empty());
        assert_eq!(Span::quadric(0.0, 0.0, -1.0), Span::ALL);
        assert!(Span::quadric(0.0, 0.0, 1.0).is_empty());
        // Linear (a line parallel to a cone's side): 2 t - 3 <= 0 before 1.5, -2 t + 3 <= 0 after it.
        assert_eq!(Span::quadric(0.0, 1.0, -3.0), span(f64::NEG_INFINITY, 1.5));
        assert_eq!(Span::quadric(0.0, -1.0, 3.0), span(1.5, f64::INFINITY));
        // Large, nearly cancelling coefficients still give accurate roots: (t - 1e-8)(t - 1e8).
        let s = Span::quadric(1.0, -0.5 * (1e8 + 1e-8), 1.0);
        assert!((s.enter - 1e-8).abs() < 1e-22 && (s.exit - 1e8).abs() < 1e-6, "{s:?}");
    }

    #[test]
    fn a_nan_span_overlaps_nothing() {
        let nan = Span::slab(f64::NAN, 1.0, -1.0, 1.0);
        assert!(nan.is_empty() && Span::ALL.and(nan).is_empty() && nan.and(Span::ALL).is_empty());
    }
}
