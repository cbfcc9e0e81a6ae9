use std::collections::HashMap;

use super::Mesh;

/// How the triangles of a mesh fit together along their edges.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topology {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges used by exactly one triangle (holes, or the cut where a surface leaves the grid).
    pub boundary_edges: usize,
    /// Edges used by three or more triangles.
    pub non_manifold_edges: usize,
    /// Edges used twice in the same direction: the two triangles disagree about which side is out.
    pub misoriented_edges: usize,
    /// Vertices used by at least one triangle.
    pub used_vertices: usize,
}

impl Topology {
    /// True when every edge has exactly two triangles that traverse it in opposite directions: a
    /// closed, consistently oriented surface.
    pub fn is_watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }

    /// Euler characteristic V - E + F over the used vertices (2 for a sphere, 0 for a torus;
    /// 2 - 2g for a closed orientable surface of genus g).
    pub fn euler_characteristic(&self, faces: usize) -> i64 {
        self.used_vertices as i64 - self.edges as i64 + faces as i64
    }
}

impl Mesh {
    /// Edge-sharing statistics of the triangles.
    pub fn topology(&self) -> Topology {
        // Per undirected edge: (uses in the low->high direction, uses in the high->low direction).
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(self.triangles.len() * 3 / 2);
        let mut used = vec![false; self.vertices.len()];
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                used[a as usize] = true;
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                if a < b { e.0 += 1 } else { e.1 += 1 }
            }
        }
        let mut topo = Topology {
            edges: edges.len(),
            boundary_edges: 0,
            non_manifold_edges: 0,
            misoriented_edges: 0,
            used_vertices: used.iter().filter(|&&u| u).count(),
        };
        for &(f, b) in edges.values() {
            match f + b {
                1 => topo.boundary_edges += 1,
                2 if f != 1 => topo.misoriented_edges += 1,
                2 => {}
                _ => topo.non_manifold_edges += 1,
            }
        }
        topo
    }

    /// Euler characteristic V - E + F of the mesh (see [`Topology::euler_characteristic`]).
    pub fn euler_characteristic(&self) -> i64 {
        self.topology().euler_characteristic(self.triangles.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nsr_sdf::Vec3;

    fn tetra(flip_one: bool) -> Mesh {
        let v = vec![Vec3::zeros(), Vec3::x(), Vec3::y(), Vec3::z()];
        let mut t = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        if flip_one {
            t[3] = [1, 3, 2];
        }
        Mesh::new(v, vec![Vec3::z(); 4], t).unwrap()
    }

    #[test]
    fn closed_tetrahedron() {
        let m = tetra(false);
        let t = m.topology();
        assert!(t.is_watertight(), "{t:?}");
        assert_eq!(m.euler_characteristic(), 2);
        // Volume of the unit corner tetrahedron is 1/6, positive when wound outward.
        assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn flipped_face_and_hole_are_detected() {
        let t = tetra(true).topology();
        assert_eq!(t.misoriented_edges, 3);
        let mut m = tetra(false);
        m.triangles.pop();
        let t = m.topology();
        assert_eq!((t.boundary_edges, t.is_watertight()), (3, false));
    }
}
