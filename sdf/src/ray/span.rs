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

    /// The part in both solids.
    pub fn and(self, other: Span) -> Span {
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

    /// Where a convex solid bounded by a quadric holds the line: its boundary points are the roots of
    /// `q(t) = a t^2 + 2 b t + c` at which `sheet` holds (the sheet that bounds the solid, e.g. one nappe of a
    /// cone; always true for a sphere), and the solid is where `q <= 0` on that sheet's side.
    ///
    /// The boundary points cut the line into stretches that are each all inside or all outside; the span joins
    /// those inside (a bounded span, a half-line along a cone, a point where the line touches). With no boundary
    /// point the line is inside everywhere or nowhere.
    pub fn quadric(a: f64, b: f64, c: f64, sheet: impl Fn(f64) -> bool) -> Span {
        let q = |t: f64| (a * t + 2.0 * b) * t + c;
        let mut roots = [f64::NAN; 2];
        if a == 0.0 {
            if b != 0.0 {
                roots[0] = -c / (2.0 * b);
            }
        } else {
            let disc = b * b - a * c;
            if disc >= 0.0 {
                // The root formula without cancellation: h has the sign of -b, so neither root subtracts.
                let h = -(b + disc.sqrt().copysign(b));
                roots = if h == 0.0 { [0.0, 0.0] } else { [h / a, c / h] };
            }
        }
        roots.sort_by(f64::total_cmp);
        let inside = |t: f64| sheet(t) && q(t) <= 0.0;
        let (mut ends, mut n) = ([f64::NAN; 2], 0);
        for t in roots.into_iter().filter(|t| t.is_finite() && sheet(*t)) {
            ends[n] = t;
            n += 1;
        }
        if n == 0 {
            return if inside(0.0) { Span::ALL } else { Span::EMPTY };
        }
        let (first, last) = (ends[0], ends[n - 1]);
        // The line is inside or outside all along each stretch between boundary points, so one probe each tells.
        let mut span = Span::EMPTY;
        if inside(first - first.abs().max(1.0)) {
            span = span.hull(Span { enter: f64::NEG_INFINITY, exit: first });
        }
        if first < last && inside(0.5 * (first + last)) {
            span = span.hull(Span { enter: first, exit: last });
        }
        if inside(last + last.abs().max(1.0)) {
            span = span.hull(Span { enter: last, exit: f64::INFINITY });
        }
        // No stretch inside: the line touches the solid at a point.
        if span.is_empty() { Span { enter: first, exit: first } } else { span }
    }

    /// Where `|w + t d - center| <= radius`, for the line `(w, d)`.
    pub fn ball(w: Vec3d, d: Vec3d, center: Vec3d, radius: f64) -> Span {
        let w = w - center;
        Span::quadric(d.dot(&d), w.dot(&d), w.dot(&w) - radius * radius, |_| true)
    }

    /// Where the line `(w, d)` is within `radius` of the axis through `point` along the unit `axis`: an
    /// infinite cylinder.
    pub fn tube(w: Vec3d, d: Vec3d, point: Vec3d, axis: Vec3d, radius: f64) -> Span {
        let w = w - point;
        let (w, d) = (w - axis * w.dot(&axis), d - axis * d.dot(&axis));
        Span::quadric(d.dot(&d), w.dot(&d), w.dot(&w) - radius * radius, |_| true)
    }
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
        assert_eq!(Span::quadric(1.0, -2.0, 3.0, |_| true), span(1.0, 3.0));
        // Tangent: (t - 2)^2.
        assert_eq!(Span::quadric(1.0, -2.0, 4.0, |_| true), span(2.0, 2.0));
        // No real root, outside; a line along a cylinder's axis: a = b = 0, inside everywhere or nowhere.
        assert!(Span::quadric(1.0, 0.0, 1.0, |_| true).is_empty());
        assert_eq!(Span::quadric(0.0, 0.0, -1.0, |_| true), Span::ALL);
        assert!(Span::quadric(0.0, 0.0, 1.0, |_| true).is_empty());
        // The solid cone |x| <= z along x = 1 - t, z = 2 - t: q = (1 - t)^2 - (2 - t)^2 = 2 t - 3 has one root,
        // at 1.5, where q rises, so the line is inside before it.
        assert_eq!(Span::quadric(0.0, 1.0, -3.0, |t| 2.0 - t >= 0.0), span(f64::NEG_INFINITY, 1.5));
        // A root on the other nappe bounds nothing: the line x = t, z = 0.5 t - 1 has roots at t = -2 and
        // t = 2/3 with z < 0 at both, so it never meets the upper cone.
        let (a, b, c) = (1.0 - 0.25, 0.5, -1.0);
        assert!(Span::quadric(a, b, c, |t| 0.5 * t - 1.0 >= 0.0).is_empty());
        // Large, nearly cancelling coefficients still give accurate roots: (t - 1e-8)(t - 1e8).
        let s = Span::quadric(1.0, -0.5 * (1e8 + 1e-8), 1.0, |_| true);
        assert!((s.enter - 1e-8).abs() < 1e-22 && (s.exit - 1e8).abs() < 1e-6, "{s:?}");
    }
}
