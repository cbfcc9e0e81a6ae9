//! The span of a line `(o, d)` in each convex primitive, in the primitive's frame and in f64: every primitive but
//! the torus is convex, so its boundary is crossed at most twice and slabs and quadrics find the crossings exactly.

use super::span::{Span, roots};
use super::{Vec3d, f64s};
use crate::primitives::{
    CappedCone, CappedCylinder, Capsule, Cuboid, Ellipsoid, Octahedron, Plane, RoundedBox, Sphere,
};

/// The quadric: `|p - center| <= radius`.
pub(crate) fn sphere(s: &Sphere, o: Vec3d, d: Vec3d) -> Span {
    Span::ball(o, d, f64s(s.center), s.radius as f64)
}

/// The unit sphere after scaling each axis by the radii: `|(p - center) / radii| <= 1`.
pub(crate) fn ellipsoid(e: &Ellipsoid, o: Vec3d, d: Vec3d) -> Span {
    let r = f64s(e.radii);
    Span::ball((o - f64s(e.center)).component_div(&r), d.component_div(&r), Vec3d::zeros(), 1.0)
}

pub(crate) fn axis_box(o: Vec3d, d: Vec3d, center: Vec3d, half: Vec3d) -> Span {
    (0..3).fold(Span::ALL, |s, a| s.and(Span::slab(o[a], d[a], center[a] - half[a], center[a] + half[a])))
}

/// Three slabs.
pub(crate) fn cuboid(b: &Cuboid, o: Vec3d, d: Vec3d) -> Span {
    axis_box(o, d, f64s(b.center), f64s(b.half_extents))
}

/// Four slabs: `|x| + |y| + |z| <= size` is `|n . p| <= size` for the normals `(1, ±1, ±1)` of its faces.
pub(crate) fn octahedron(oct: &Octahedron, o: Vec3d, d: Vec3d) -> Span {
    let o = o - f64s(oct.center);
    let size = oct.size as f64;
    let normals =
        [Vec3d::new(1.0, 1.0, 1.0), Vec3d::new(1.0, 1.0, -1.0), Vec3d::new(1.0, -1.0, 1.0), Vec3d::new(-1.0, 1.0, 1.0)];
    normals.iter().fold(Span::ALL, |s, n| s.and(Span::slab(n.dot(&o), n.dot(&d), -size, size)))
}

/// A half-space: `n . p <= offset`.
pub(crate) fn plane(p: &Plane, o: Vec3d, d: Vec3d) -> Span {
    let n = f64s(p.normal);
    Span::slab(n.dot(&o), n.dot(&d), f64::NEG_INFINITY, p.offset as f64)
}

/// An infinite cylinder around the z axis and the slab of its caps.
pub(crate) fn cylinder(c: &CappedCylinder, o: Vec3d, d: Vec3d) -> Span {
    let o = o - f64s(c.center);
    let h = c.half_height as f64;
    Span::tube(o, d, Vec3d::zeros(), Vec3d::z(), c.radius as f64).and(Span::slab(o.z, d.z, -h, h))
}

/// The solid cone `|p_xy| <= m + k z` through the two rims, and the slab of its caps. Along the line the solid is
/// where `q(t) = |p_xy|^2 - (m + k z)^2 <= 0` and the rim `m + k z` is not negative (this nappe, not its mirror
/// image through the apex), the second a half-line that ends where the line crosses the apex's plane. A line
/// steeper than the side (`a < 0`) has `q <= 0` at both ends, one in each nappe, so it is inside from its crossing
/// of this nappe on, towards where the rim grows; near the apex its two roots merge and rounding can make the
/// discriminant slightly negative, which is a double root there. A shallower line is inside between its roots.
pub(crate) fn cone(c: &CappedCone, o: Vec3d, d: Vec3d) -> Span {
    let o = o - f64s(c.center);
    let (h, r1, r2) = (c.half_height as f64, c.bottom_radius as f64, c.top_radius as f64);
    let (m, k) = (0.5 * (r1 + r2), (r2 - r1) / (2.0 * h));
    let (rim, grows) = (m + k * o.z, k * d.z);
    let a = d.x * d.x + d.y * d.y - grows * grows;
    let b = o.x * d.x + o.y * d.y - grows * rim;
    let cc = o.x * o.x + o.y * o.y - rim * rim;
    let rim_positive = Span::slab(rim, grows, 0.0, f64::INFINITY);
    let nappe = if a < 0.0 {
        let (lo, hi) = roots(a, b, cc, (b * b - a * cc).max(0.0)).unwrap_or((f64::NAN, f64::NAN));
        if grows > 0.0 { Span { enter: hi, exit: f64::INFINITY } } else { Span { enter: f64::NEG_INFINITY, exit: lo } }
    } else {
        Span::quadric(a, b, cc)
    };
    nappe.and(rim_positive).and(Span::slab(o.z, d.z, -h, h))
}

/// The points within `radius` of the segment `a b` whose nearest point is inside it: the tube around the
/// segment, cut by the slab between its ends (none for a segment of no length).
fn segment_tube(o: Vec3d, d: Vec3d, a: Vec3d, b: Vec3d, radius: f64) -> Span {
    let length = (b - a).norm();
    if length == 0.0 {
        return Span::EMPTY;
    }
    let axis = (b - a) / length;
    Span::tube(o, d, a, axis, radius).and(Span::slab(axis.dot(&(o - a)), axis.dot(&d), 0.0, length))
}

/// The balls at its ends and the tube between them.
pub(crate) fn capsule(c: &Capsule, o: Vec3d, d: Vec3d) -> Span {
    let (a, b, radius) = (f64s(c.a), f64s(c.b), c.radius as f64);
    Span::ball(o, d, a, radius).hull(Span::ball(o, d, b, radius)).hull(segment_tube(o, d, a, b, radius))
}

/// The inner box grown by the radius: a point within `radius` of the inner box is within it of a face (one of
/// three boxes, each the inner box grown along one axis), of an edge (one of twelve tubes) or of a corner (one of
/// eight balls).
pub(crate) fn rounded_box(r: &RoundedBox, o: Vec3d, d: Vec3d) -> Span {
    let (center, radius) = (f64s(r.center), r.radius as f64);
    let inner = f64s(r.half_extents).add_scalar(-radius);
    let corner = |s: [f64; 3]| center + Vec3d::new(s[0] * inner.x, s[1] * inner.y, s[2] * inner.z);
    let mut span = Span::EMPTY;
    for k in 0..8 {
        let signs = [k & 1, (k >> 1) & 1, (k >> 2) & 1].map(|bit| if bit == 1 { 1.0 } else { -1.0 });
        span = span.hull(Span::ball(o, d, corner(signs), radius));
    }
    for a in 0..3 {
        let mut grown = inner;
        grown[a] += radius;
        span = span.hull(axis_box(o, d, center, grown));
        let (j, k) = ((a + 1) % 3, (a + 2) % 3);
        for (sj, sk) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let (mut start, mut stop) = ([0.0; 3], [0.0; 3]);
            (start[j], start[k], stop[j], stop[k]) = (sj, sk, sj, sk);
            (start[a], stop[a]) = (-1.0, 1.0);
            span = span.hull(segment_tube(o, d, corner(start), corner(stop), radius));
        }
    }
    span
}
