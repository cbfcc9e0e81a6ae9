//! Peak heap use and wall time of marching cubes on the torus, by a counting global allocator.
//!
//! `cargo run --release -p nsr-render --example marching_cubes_memory -- 256`
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use nsr_render::mesh::MarchingCubes;
use nsr_sdf::{Aabb, Vec3, primitives::Torus};

/// The system allocator, keeping the live and the highest live byte counts.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

fn main() {
    let res: usize = std::env::args().nth(1).map_or(256, |a| a.parse().expect("resolution: a whole number"));
    let torus = Torus::new(Vec3::zeros(), 1.0, 0.25);
    let bounds = Aabb::new(Vec3::repeat(-1.5), Vec3::repeat(1.5));
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let start = Instant::now();
    let mesh = MarchingCubes::new(res, bounds).extract(&torus).expect("torus extracts");
    let secs = start.elapsed().as_secs_f64();
    let mib = |b: usize| b as f64 / (1 << 20) as f64;
    let out = mesh.vertices.len() * 24 + mesh.triangles.len() * 12;
    println!(
        "resolution {res}^3: {:.3} s, {} vertices, {} triangles, peak heap {:.1} MiB (output mesh {:.1} MiB, \
         a full f32 grid would be {:.1} MiB)",
        secs,
        mesh.vertices.len(),
        mesh.triangles.len(),
        mib(PEAK.load(Ordering::Relaxed) - before),
        mib(out),
        mib(res * res * res * 4)
    );
}
