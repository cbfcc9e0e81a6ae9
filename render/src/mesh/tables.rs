//! The marching-cubes case table, generated from the cube's geometry rather than typed in.
//!
//! Corner `c` of the unit cell sits at offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`. A corner is
//! *inside* when its value is below the iso level. For each of the 256 inside/outside patterns the
//! surface's boundary on every face is a set of directed segments between crossing edges; chaining
//! them gives closed loops, each triangulated as a fan.
//!
//! Two rules make the result watertight and consistently oriented:
//! - Segments on a face depend only on that face's four corners, so the two cells sharing a face
//!   draw the same segments, in opposite directions (each cell walks the face counter-clockwise
//!   about its own outward normal). On an ambiguous face (inside corners on one diagonal) the
//!   inside corners are always kept apart.
//! - Walking a face counter-clockwise about the outward normal, a segment runs from the crossing
//!   entering an inside corner to the next crossing; loops chained this way wind so that the
//!   right-hand-rule normal points from inside to outside (towards increasing value).
use std::sync::OnceLock;

/// The 12 cell edges as `(start corner, axis)`; the end corner is `start | (1 << axis)`.
/// Numbered axis-major: edges `4a..4a+4` run along axis `a`.
pub(crate) const EDGES: [(u8, u8); 12] = edges();

const fn edges() -> [(u8, u8); 12] {
    let mut out = [(0u8, 0u8); 12];
    let mut k = 0;
    let mut axis = 0u8;
    while axis < 3 {
        let mut c = 0u8;
        while c < 8 {
            if c & (1 << axis) == 0 {
                out[k] = (c, axis);
                k += 1;
            }
            c += 1;
        }
        axis += 1;
    }
    out
}

/// Offset of corner `c` in cells.
pub(crate) fn corner_offset(c: u8) -> [usize; 3] {
    [(c & 1) as usize, ((c >> 1) & 1) as usize, ((c >> 2) & 1) as usize]
}

/// The edge joining corners `a` and `b` (which must differ in exactly one bit).
fn edge_between(a: u8, b: u8) -> u8 {
    let (lo, diff) = (a & b, a ^ b);
    debug_assert!(diff.count_ones() == 1);
    let axis = diff.trailing_zeros() as u8;
    EDGES.iter().position(|&(s, ax)| s == lo && ax == axis).expect("corners share an edge") as u8
}

/// The four corners of face `(axis, side)`, counter-clockwise about the outward normal.
fn face_corners(axis: u8, side: u8) -> [u8; 4] {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let base = side << axis;
    // (0,0), (1,0), (1,1), (0,1) in (u, v) is counter-clockwise about +axis because u x v = axis.
    let ccw = [0u8, 1 << u, (1 << u) | (1 << v), 1 << v].map(|o| base | o);
    if side == 1 { ccw } else { [ccw[3], ccw[2], ccw[1], ccw[0]] }
}

/// Triangles (as triples of cell edges) for each of the 256 corner patterns.
pub(crate) struct CaseTable {
    tris: Vec<[u8; 3]>,
    offsets: [u16; 257],
}

impl CaseTable {
    /// The triangles for pattern `case` (bit `c` set when corner `c` is inside).
    pub(crate) fn triangles(&self, case: u8) -> &[[u8; 3]] {
        let c = case as usize;
        &self.tris[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

/// The table, built on first use.
pub(crate) fn case_table() -> &'static CaseTable {
    static TABLE: OnceLock<CaseTable> = OnceLock::new();
    TABLE.get_or_init(build)
}

fn build() -> CaseTable {
    let mut tris = Vec::new();
    let mut offsets = [0u16; 257];
    for case in 0..=255u8 {
        for lp in loops(case) {
            let before = tris.len();
            assert!(triangulate(&lp, &mut tris), "case {case}: loop {lp:?} has no face-safe triangulation");
            debug_assert_eq!(tris.len() - before, lp.len() - 2);
        }
        offsets[case as usize + 1] = tris.len() as u16;
    }
    CaseTable { tris, offsets }
}

/// The two faces `(axis, side)` that contain edge `e`.
fn edge_faces(e: u8) -> [(u8, u8); 2] {
    let (s, axis) = EDGES[e as usize];
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    [(u, (s >> u) & 1), (v, (s >> v) & 1)]
}

/// True when edges `a` and `b` lie on a common face. A triangle side joining such edges, unless
/// it is a loop segment, could coincide with one drawn by the neighbour across that face, giving
/// an edge with four triangles; sides between edges with no common face belong to this cell only.
fn share_face(a: u8, b: u8) -> bool {
    edge_faces(a).iter().any(|f| edge_faces(b).contains(f))
}

/// Triangulate the polygon `poly` (in winding order) with no diagonal between edges on a common
/// face, appending to `out`; false when there is none. Backtracking over the apex of the triangle on
/// side (poly[0], poly[1]); loops have at most 12 vertices, and this runs once per table.
fn triangulate(poly: &[u8], out: &mut Vec<[u8; 3]>) -> bool {
    let k = poly.len();
    if k == 3 {
        out.push([poly[0], poly[1], poly[2]]);
        return true;
    }
    for m in 2..k {
        let ok_left = m == 2 || !share_face(poly[1], poly[m]);
        let ok_right = m == k - 1 || !share_face(poly[m], poly[0]);
        if !(ok_left && ok_right) {
            continue;
        }
        let mark = out.len();
        out.push([poly[0], poly[1], poly[m]]);
        let left: Vec<u8> = poly[1..=m].to_vec();
        let right: Vec<u8> = poly[m..].iter().copied().chain([poly[0]]).collect();
        if (left.len() < 3 || triangulate(&left, out)) && (right.len() < 3 || triangulate(&right, out)) {
            return true;
        }
        out.truncate(mark);
    }
    false
}

/// The closed loops of crossing edges for one pattern, each in outward-winding order.
pub(crate) fn loops(case: u8) -> Vec<Vec<u8>> {
    let inside = |c: u8| case & (1 << c) != 0;
    // next[e] = the edge that the segment starting at crossing edge e runs to.
    let mut next = [u8::MAX; 12];
    for axis in 0..3 {
        for side in 0..2 {
            let f = face_corners(axis, side);
            for i in 0..4 {
                let (a, b) = (f[i], f[(i + 1) % 4]);
                if inside(a) || !inside(b) {
                    continue;
                }
                // Entering the inside corner b: run to the next crossing counter-clockwise, which
                // leaves b's inside region on this face (so diagonal inside corners stay apart).
                let j = (1..4).map(|s| (i + s) % 4).find(|&j| inside(f[j]) != inside(f[(j + 1) % 4])).unwrap();
                next[edge_between(a, b) as usize] = edge_between(f[j], f[(j + 1) % 4]);
            }
        }
    }
    let mut seen = [false; 12];
    let mut out = Vec::new();
    for start in 0..12u8 {
        if next[start as usize] == u8::MAX || seen[start as usize] {
            continue;
        }
        let mut lp = Vec::new();
        let mut e = start;
        while !seen[e as usize] {
            seen[e as usize] = true;
            lp.push(e);
            e = next[e as usize];
        }
        debug_assert_eq!(e, start, "segments chain into closed loops");
        out.push(lp);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn crossings(case: u8) -> usize {
        EDGES.iter().filter(|&&(s, a)| ((case >> s) & 1) != ((case >> (s | (1 << a))) & 1)).count()
    }

    #[test]
    fn every_crossing_edge_is_in_exactly_one_loop() {
        for case in 0..=255u8 {
            let ls = loops(case);
            let mut count = [0; 12];
            for e in ls.iter().flatten() {
                count[*e as usize] += 1;
            }
            assert_eq!(count.iter().sum::<usize>(), crossings(case), "case {case}");
            assert!(count.iter().all(|&c| c <= 1), "case {case}");
            assert!(ls.iter().all(|l| l.len() >= 3), "case {case}: a loop needs three edges");
        }
    }

    #[test]
    fn diagonals_never_join_edges_of_one_face() {
        for case in 0..=255u8 {
            let segments: Vec<(u8, u8)> =
                loops(case).iter().flat_map(|l| (0..l.len()).map(|i| (l[i], l[(i + 1) % l.len()]))).collect();
            for t in case_table().triangles(case) {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    let on_loop = segments.contains(&(a, b)) || segments.contains(&(b, a));
                    assert!(on_loop || !share_face(a, b), "case {case}: side {a}-{b}");
                }
            }
        }
    }

    #[test]
    fn known_cases() {
        let t = case_table();
        assert!(t.triangles(0).is_empty() && t.triangles(255).is_empty());
        // One corner inside: one triangle. Two opposite corners of a face (ambiguous face, kept
        // apart): two triangles. One face fully inside: a quad, two triangles.
        assert_eq!(t.triangles(0b0000_0001).len(), 1);
        assert_eq!(t.triangles(0b0000_1001).len(), 2);
        assert_eq!(loops(0b0000_1001).len(), 2);
        assert_eq!(loops(0b0000_1111).len(), 1);
        // Inside corners 0 and 7 (body diagonal): two separate corner triangles.
        assert_eq!(loops(0b1000_0001).len(), 2);
    }

    #[test]
    fn triangles_face_from_inside_to_outside() {
        // With corner values -1 inside / +1 outside, edge crossings are the edge midpoints; the
        // summed area vector of each loop must point from the inside corners' mean to the outside
        // corners' mean, whichever pattern.
        let mid = |e: u8| {
            let (s, a) = EDGES[e as usize];
            let o = corner_offset(s);
            let mut p = [o[0] as f32, o[1] as f32, o[2] as f32];
            p[a as usize] += 0.5;
            p
        };
        for case in 1..255u8 {
            let (mut inn, mut out, mut ni, mut no) = ([0f32; 3], [0f32; 3], 0.0, 0.0);
            for c in 0..8u8 {
                let o = corner_offset(c).map(|v| v as f32);
                let (acc, n) = if case & (1 << c) != 0 { (&mut inn, &mut ni) } else { (&mut out, &mut no) };
                (0..3).for_each(|k| acc[k] += o[k]);
                *n += 1.0;
            }
            let dir: Vec<f32> = (0..3).map(|k| out[k] / no - inn[k] / ni).collect();
            let mut area = [0f32; 3];
            for tri in case_table().triangles(case) {
                let [a, b, c] = tri.map(mid);
                let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                area[0] += u[1] * v[2] - u[2] * v[1];
                area[1] += u[2] * v[0] - u[0] * v[2];
                area[2] += u[0] * v[1] - u[1] * v[0];
            }
            let dot: f32 = (0..3).map(|k| area[k] * dir[k]).sum();
            // Patterns whose inside and outside means coincide (e.g. two opposite tetrahedra) have
            // no preferred direction; every other pattern must agree strictly.
            let dir_len: f32 = dir.iter().map(|d| d * d).sum();
            if dir_len > 1e-6 {
                assert!(dot > 0.0, "case {case:#010b}: area vector {area:?} against {dir:?}");
            }
        }
    }
}
