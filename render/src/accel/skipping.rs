//! Empty-space skipping: a costly field behind an [`OccupancyGrid`], so that a sphere tracer's queries in cells
//! that cannot hold the surface are answered by the grid's conservative bound and only the rest reach the field.
//!
//! The answers there are lower bounds on the distance, not the field's values, so this is a field for *tracing*
//! (where a step no longer than the distance to the surface is all that matters) and not for marching cubes or
//! anything else that interpolates values. Near the surface (every point where the grid gives no bound) the
//! answers are the field's own values times the cell's [`OccupancyGrid::field_scale`] (>= 1). Every answer, bound
//! or field value, is then lengthened by [`GridSettings::overstep`](super::GridSettings::overstep) with its sign
//! kept, so the zero set and the signs are the field's: hits are the field's zeros (found by the tracer's sign test
//! and bisection) and the normals are the field's.

use super::OccupancyGrid;
use super::occupancy::Answer;
use nsr_sdf::{Aabb, Points, Sdf, Vec3};
use std::cell::RefCell;

/// Per-thread gather buffers: the indices, coordinates and distances of the points the field must answer.
#[derive(Default)]
struct Gather {
    index: Vec<u32>,
    scale: Vec<f32>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    d: Vec<f32>,
}

thread_local! {
    static GATHER: RefCell<Gather> = RefCell::new(Gather::default());
}

/// `field` with empty space answered by `grid` (built over `field`, see [`OccupancyGrid::build`]).
pub struct SkippingSdf<S> {
    field: S,
    grid: OccupancyGrid,
}

impl<S: Sdf> SkippingSdf<S> {
    /// Puts `grid` in front of `field`; the grid must have been built from this field.
    pub fn new(field: S, grid: OccupancyGrid) -> Self {
        Self { field, grid }
    }

    /// The field behind the grid.
    pub fn field(&self) -> &S {
        &self.field
    }

    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// How many of `points` a [`Sdf::distance_batch`] call would hand to the field (for measuring what skipping
    /// saves).
    pub fn field_points(&self, points: Points<'_>) -> usize {
        (0..points.len()).filter(|&i| self.grid.bound(points.get(i)).is_none()).count()
    }
}

impl<S: Sdf> Sdf for SkippingSdf<S> {
    fn distance(&self, p: Vec3) -> f32 {
        self.grid.lengthen(match self.grid.answer(p) {
            Answer::Bound(b) => b,
            Answer::Field { scale } => self.field.distance(p) * scale,
        })
    }

    fn gradient(&self, p: Vec3) -> Vec3 {
        self.field.gradient(p)
    }

    fn normal(&self, p: Vec3) -> Vec3 {
        self.field.normal(p)
    }

    fn bounds(&self) -> Aabb {
        self.field.bounds()
    }

    fn sublevel_bounds(&self, level: f32) -> Aabb {
        self.field.sublevel_bounds(level)
    }

    fn lipschitz(&self) -> f32 {
        self.field.lipschitz()
    }

    fn distance_batch(&self, points: Points<'_>, out: &mut [f32]) {
        assert_eq!(points.len(), out.len(), "distance_batch: output length differs from the batch");
        // Taken out of the thread-local for the call: the field may run parallel work during which this thread
        // picks up another tracer band that lands here again (it then starts from fresh buffers).
        let mut g = GATHER.with(|g| g.take());
        for v in [&mut g.scale, &mut g.x, &mut g.y, &mut g.z] {
            v.clear();
        }
        g.index.clear();
        for (i, o) in out.iter_mut().enumerate() {
            let p = points.get(i);
            match self.grid.answer(p) {
                Answer::Bound(b) => *o = self.grid.lengthen(b),
                Answer::Field { scale } => {
                    g.index.push(i as u32);
                    g.scale.push(scale);
                    g.x.push(p.x);
                    g.y.push(p.y);
                    g.z.push(p.z);
                }
            }
        }
        if !g.index.is_empty() {
            g.d.resize(g.index.len(), 0.0);
            let Gather { index, scale, x, y, z, d } = &mut g;
            self.field.distance_batch(Points::new(x, y, z), d);
            for ((&i, &v), &s) in index.iter().zip(d.iter()).zip(scale.iter()) {
                out[i as usize] = self.grid.lengthen(v * s);
            }
        }
        GATHER.with(|cell| cell.replace(g));
    }

    fn normal_batch(&self, points: Points<'_>, out: &mut [Vec3]) {
        self.field.normal_batch(points, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::GridSettings;
    use crate::camera::{UpAxis, surround};
    use crate::{TraceSettings, trace};
    use nsr_sdf::primitives::Sphere;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn tracing_through_the_grid_finds_the_same_hits() {
        let s = Sphere { center: Vec3::new(0.1, -0.2, 0.05), radius: 0.6 };
        let grid = OccupancyGrid::build(
            &s,
            s.bounds().padded(0.2),
            GridSettings { resolution: 24, ..Default::default() },
            0.0,
        );
        let fast = SkippingSdf::new(&s, grid);
        let settings = TraceSettings::default();
        for cam in surround(3, 3.0, 2.0, UpAxis::Y, 48, 40).unwrap() {
            let (a, b) = (trace(&s, &cam, &settings), trace(&fast, &cam, &settings));
            for px in 0..cam.pixels() {
                let ray = cam.ray(px % cam.width, px / cam.width);
                // The distance from the centre to the ray's line decides hit or miss; rays within f32 rounding
                // (1e-5 of t ~ 3) of tangent may go either way (so may those whose chord is shorter than the
                // overstep, 4e-3, which a step can pass over: they are within 4e-3^2 / 8R = 3e-6 of tangent).
                // The plain tracer may also miss rays that clip the sphere near its silhouette (it crawls there
                // and runs out of iterations), so only the grid's trace is held to this.
                let oc = ray.origin - s.center;
                let miss_by = (oc - ray.dir * oc.dot(&ray.dir)).norm() - s.radius;
                if miss_by.abs() > 1e-5 {
                    assert_eq!(b.t[px].is_finite(), miss_by < 0.0, "pixel {px}, {miss_by} from tangent");
                }
            }
            for (px, (&ta, &tb)) in
                a.t.iter().zip(&b.t).enumerate().filter(|(_, (ta, tb))| ta.is_finite() && tb.is_finite())
            {
                let ray = cam.ray(px % cam.width, px / cam.width);
                // The exact first intersection of the ray with the sphere, and the cosine of its incidence.
                let oc = ray.origin - s.center;
                let half_b = oc.dot(&ray.dir);
                let exact = -half_b - (half_b * half_b - oc.norm_squared() + s.radius * s.radius).sqrt();
                let cos = -((ray.at(exact) - s.center) / s.radius).dot(&ray.dir);
                // A hit stops where the returned value is below eps (1e-5; the grid's scale >= 1 only makes the
                // distance smaller there) and never crosses the surface, so it lies within eps / cos of the
                // intersection along the ray; 1e-6 is f32 rounding of t ~ 3.
                let tol = settings.eps / cos + 1e-6;
                assert!((ta - exact).abs() <= tol && (tb - exact).abs() <= tol, "{ta} and {tb} vs {exact}");
            }
        }
    }

    /// A sphere's distance times `slope` (< 1: a lower bound that makes the tracer crawl, as a network's
    /// conservative steps do), counting the points it is asked for.
    struct Crawling {
        s: Sphere,
        slope: f32,
        asked: AtomicUsize,
    }

    impl Sdf for Crawling {
        fn distance(&self, p: Vec3) -> f32 {
            self.asked.fetch_add(1, Ordering::Relaxed);
            self.slope * self.s.distance(p)
        }
        fn bounds(&self) -> Aabb {
            self.s.bounds()
        }
    }

    #[test]
    fn the_grid_answers_most_of_the_march() {
        let s = Sphere { center: Vec3::new(0.1, -0.2, 0.05), radius: 0.6 };
        let crawling = || Crawling { s, slope: 0.25, asked: AtomicUsize::new(0) };
        let (plain, behind) = (crawling(), crawling());
        let grid = OccupancyGrid::build(
            &plain,
            s.bounds().padded(0.2),
            GridSettings { resolution: 24, ..Default::default() },
            0.0,
        );
        plain.asked.store(0, Ordering::Relaxed);
        let fast = SkippingSdf::new(&behind, grid);
        let settings = TraceSettings { max_iters: 256, ..TraceSettings::default() };
        for cam in surround(3, 3.0, 2.0, UpAxis::Y, 48, 40).unwrap() {
            trace(&plain, &cam, &settings);
            trace(&fast, &cam, &settings);
        }
        // Measured: 50000 queries plain, 12341 behind the grid. The claim is "most" (under half); an exact
        // sphere would not show it, because the tracer's long steps already reach its surface in a few queries.
        let (p, f) = (plain.asked.into_inner(), behind.asked.into_inner());
        eprintln!("field queries: {p} plain, {f} behind the grid");
        assert!(p > 0 && f * 2 < p, "the grid left {f} of {p} queries to the field");
    }

    #[test]
    fn batch_answers_equal_single_answers_and_count_field_points() {
        let s = Sphere { center: Vec3::zeros(), radius: 0.5 };
        let grid = OccupancyGrid::build(
            &s,
            s.bounds().padded(0.1),
            GridSettings { resolution: 12, ..Default::default() },
            0.0,
        );
        let fast = SkippingSdf::new(&s, grid);
        let xs: Vec<f32> = (0..200).map(|i| -0.7 + 0.007 * i as f32).collect();
        let (ys, zs) = (vec![0.01; 200], vec![-0.02; 200]);
        let pts = Points::new(&xs, &ys, &zs);
        let mut out = vec![0.0; 200];
        fast.distance_batch(pts, &mut out);
        for (i, &o) in out.iter().enumerate() {
            assert_eq!(o, fast.distance(pts.get(i)));
        }
        let exact = out
            .iter()
            .enumerate()
            .filter(|&(i, &o)| o == fast.grid().lengthen(s.distance(pts.get(i)) * fast.grid().field_scale(pts.get(i))))
            .count();
        let field = fast.field_points(pts);
        assert!(field > 0 && field < 200, "{field}");
        // Every field answer is the sphere's own value times its cell's scale, lengthened; grid answers may
        // coincide with it only by chance.
        assert!(exact >= field);
    }
}
