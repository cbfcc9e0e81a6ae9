use nsr_sdf::{Aabb, Vec3};

use super::DataErrorKind;

/// A point cloud: positions and, when the file has them, one unit normal per point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointCloud {
    /// Positions.
    pub points: Vec<Vec3>,
    /// Normals, one per point, when the source provides them.
    pub normals: Option<Vec<Vec3>>,
}

impl PointCloud {
    /// A checked cloud: at least one point, every coordinate finite, normals (if any) one per
    /// point and of nonzero length; normals are rescaled to unit length.
    pub fn new(points: Vec<Vec3>, normals: Option<Vec<Vec3>>) -> Result<Self, DataErrorKind> {
        if points.is_empty() {
            return Err(DataErrorKind::Empty);
        }
        check_finite("point", &points)?;
        let normals = match normals {
            None => None,
            Some(n) => {
                if n.len() != points.len() {
                    return Err(DataErrorKind::Normals(format!("{} normals for {} points", n.len(), points.len())));
                }
                check_finite("normal", &n)?;
                if let Some(i) = n.iter().position(|v| v.norm() == 0.0) {
                    return Err(DataErrorKind::Normals(format!("normal {i} has zero length")));
                }
                Some(n.into_iter().map(|v| v.normalize()).collect())
            }
        };
        Ok(Self { points, normals })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no points (never, for a cloud built by [`PointCloud::new`]).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Mean position, accumulated in f64.
    pub fn mean(&self) -> Vec3 {
        let mut s = [0.0f64; 3];
        for p in &self.points {
            (0..3).for_each(|k| s[k] += p[k] as f64);
        }
        let n = self.points.len().max(1) as f64;
        Vec3::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
    }

    /// Move every point by `offset`.
    pub fn translate(&mut self, offset: Vec3) {
        self.points.iter_mut().for_each(|p| *p += offset);
    }

    /// Subtract the mean, as the assignment centres its training cloud, and return that mean so
    /// a held-out cloud can be moved by the same amount.
    pub fn centre(&mut self) -> Vec3 {
        let m = self.mean();
        self.translate(-m);
        m
    }

    /// Every `step`-th point from `start` (numpy's `verts[start::step]`), normals alike.
    pub fn strided(&self, start: usize, step: usize) -> PointCloud {
        assert!(step > 0, "strided: step must be positive");
        let pick = |v: &Vec<Vec3>| v.iter().skip(start).step_by(step).copied().collect::<Vec<_>>();
        PointCloud { points: pick(&self.points), normals: self.normals.as_ref().map(pick) }
    }

    /// The assignment's split: `verts[::2]` to train on and `verts[1::2]` held out.
    pub fn split_even_odd(&self) -> (PointCloud, PointCloud) {
        (self.strided(0, 2), self.strided(1, 2))
    }

    /// Smallest box holding every point.
    pub fn bounds(&self) -> Aabb {
        self.points.iter().fold(Aabb::empty(), |b, p| Aabb::new(b.min.inf(p), b.max.sup(p)))
    }
}

fn check_finite(what: &'static str, v: &[Vec3]) -> Result<(), DataErrorKind> {
    match v.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        None => Ok(()),
        Some(index) => Err(DataErrorKind::NonFinite { what, index, x: v[index].x, y: v[index].y, z: v[index].z }),
    }
}
