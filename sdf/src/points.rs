/// A batch of query points as three coordinate slices of equal length (structure of arrays),
/// so batch evaluation vectorises across points.
#[derive(Clone, Copy, Debug)]
pub struct Points<'a> {
    /// x coordinates.
    pub x: &'a [f32],
    /// y coordinates.
    pub y: &'a [f32],
    /// z coordinates.
    pub z: &'a [f32],
}

impl<'a> Points<'a> {
    /// A batch from three slices; panics if their lengths differ (a programming error).
    pub fn new(x: &'a [f32], y: &'a [f32], z: &'a [f32]) -> Self {
        assert!(x.len() == y.len() && y.len() == z.len(), "Points: coordinate slices differ in length");
        Self { x, y, z }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when the batch holds no points.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The `i`-th point.
    pub fn get(&self, i: usize) -> crate::Vec3 {
        crate::Vec3::new(self.x[i], self.y[i], self.z[i])
    }
}
