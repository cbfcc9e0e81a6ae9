//! Sphere tracing a trained network (the `points` bunny in `tests/data/bunny_points`, weights only): hit points
//! against a full-precision reference trace of the same network, and the hit mask against the silhouette of the
//! network's marching-cubes mesh (no speckle).

use nsr_autodiff::Tape;
use nsr_autodiff::ndarray::Array2;
use nsr_render::accel::GridSettings;
use nsr_render::config::Turntable;
use nsr_render::{Camera, TraceImage, TraceSettings, trace};
use nsr_sdf::{Points, Sdf, Vec3};
use nsr_train::model::{NeuralSdf, forward_var};
use nsr_train::points::{extract_mesh, load_field};
use std::path::PathBuf;

fn bunny() -> NeuralSdf {
    load_field(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bunny_points")).unwrap().0
}

/// Reference march step: crossings closer together than this (features thinner than 4e-3) are invisible to the
/// reference; the bunny's thinnest part (the ears) is ~0.05 thick.
const REF_STEP: f32 = 4e-3;

/// The network in f64 (weights widened exactly from f32) at `x` (`N x 3`).
fn distances_f64(field: &NeuralSdf, x: Array2<f64>) -> Vec<f64> {
    let tape = Tape::<f64>::new();
    let w: Vec<_> = field.weights().iter().map(|a| tape.constant(a.mapv(f64::from))).collect();
    forward_var(field.config(), &w, &tape.constant(x)).value().iter().copied().collect()
}

/// The first zero crossing of the network along each ray (`None` for none inside the bounds): the f32 network
/// sampled every [`REF_STEP`] from where the ray enters the bounds to where it leaves finds the first bracket
/// with a sign change, which 50 bisections of the f64 network narrow to ~1e-15 of the bracket.
fn reference_trace(field: &NeuralSdf, cam: &Camera, pixels: &[(usize, usize)]) -> Vec<Option<f64>> {
    let b = field.bounds();
    let rays: Vec<_> = pixels.iter().map(|&(i, j)| cam.ray(i, j)).collect();
    let spans: Vec<Option<(f32, f32)>> = rays
        .iter()
        .map(|r| b.ray_interval(r.origin, r.dir.map(|v| 1.0 / v)).map(|(t0, t1)| (t0.max(0.0), t1)))
        .collect();
    let (mut xs, mut ys, mut zs, mut owner) = (vec![], vec![], vec![], vec![]);
    for (k, (r, span)) in rays.iter().zip(&spans).enumerate() {
        if let Some((t0, t1)) = *span {
            let steps = ((t1 - t0) / REF_STEP).ceil() as usize;
            for s in 0..=steps {
                let p = r.at((t0 + s as f32 * REF_STEP).min(t1));
                xs.push(p.x);
                ys.push(p.y);
                zs.push(p.z);
                owner.push((k, s));
            }
        }
    }
    let mut d = vec![0.0; xs.len()];
    field.distance_batch(Points::new(&xs, &ys, &zs), &mut d);
    // The first bracket of each ray: (t_lo, t_hi) with opposite signs.
    let mut bracket: Vec<Option<(f64, f64)>> = vec![None; rays.len()];
    for w in 1..d.len() {
        let ((k0, s0), (k1, s1)) = (owner[w - 1], owner[w]);
        if k0 == k1 && bracket[k1].is_none() && (d[w - 1] < 0.0) != (d[w] < 0.0) {
            let t0 = spans[k1].unwrap().0;
            let t = |s: usize| f64::from((t0 + s as f32 * REF_STEP).min(spans[k1].unwrap().1));
            bracket[k1] = Some((t(s0), t(s1)));
        }
    }
    let live: Vec<usize> = (0..rays.len()).filter(|&k| bracket[k].is_some()).collect();
    let point = |k: usize, t: f64| {
        let (o, dir) = (rays[k].origin.cast::<f64>(), rays[k].dir.cast::<f64>());
        o + dir * t
    };
    let eval = |ts: &[(usize, f64)]| {
        let x = Array2::from_shape_fn((ts.len(), 3), |(i, a)| point(ts[i].0, ts[i].1)[a]);
        distances_f64(field, x)
    };
    let mut lo: Vec<(usize, f64)> = live.iter().map(|&k| (k, bracket[k].unwrap().0)).collect();
    let mut hi: Vec<(usize, f64)> = live.iter().map(|&k| (k, bracket[k].unwrap().1)).collect();
    let d_lo = eval(&lo);
    for _ in 0..50 {
        let mid: Vec<(usize, f64)> = lo.iter().zip(&hi).map(|(&(k, a), &(_, b))| (k, 0.5 * (a + b))).collect();
        let d_mid = eval(&mid);
        for i in 0..mid.len() {
            if (d_mid[i] < 0.0) == (d_lo[i] < 0.0) {
                lo[i] = mid[i];
            } else {
                hi[i] = mid[i];
            }
        }
    }
    let mut out = vec![None; rays.len()];
    for (&(k, a), &(_, b)) in lo.iter().zip(&hi) {
        out[k] = Some(0.5 * (a + b));
    }
    out
}

/// Every 4th pixel of each row and column of a 64 x 64 view.
fn subset() -> Vec<(usize, usize)> {
    (0..16).flat_map(|j| (0..16).map(move |i| (4 * i + 1, 4 * j + 2))).collect()
}

fn compare(name: &str, img: &TraceImage, reference: &[Option<f64>]) -> (usize, f64) {
    let (mut mismatched, mut worst) = (0, 0.0f64);
    for (&(i, j), r) in subset().iter().zip(reference) {
        let t = img.t[j * img.camera.width + i];
        match (t.is_finite(), r) {
            (true, Some(r)) => worst = worst.max((f64::from(t) - r).abs()),
            (false, None) => {}
            _ => {
                eprintln!("{name}: pixel ({i}, {j}) traced {t}, reference {r:?}");
                mismatched += 1;
            }
        }
    }
    (mismatched, worst)
}

#[test]
fn hit_points_match_a_full_precision_reference() {
    let field = bunny();
    let cam = Turntable::POINT_CLOUD.cameras(64, 64).unwrap()[0];
    let reference = reference_trace(&field, &cam, &subset());
    let hits = reference.iter().filter(|r| r.is_some()).count();
    assert!(hits > 20, "the view shows the bunny: {hits} reference hits of 256");
    let settings = TraceSettings::default();
    // The network alone (the course's tracer with bisection and Newton) runs out of its 64 iterations on rays
    // that meet the surface through its flat regions, leaving holes; it is reported, not checked.
    let (plain_mismatched, plain_worst) = compare("plain", &trace(&field, &cam, &settings), &reference);
    eprintln!("plain: {plain_mismatched} of 256 pixels disagree on hit/miss, worst hit distance {plain_worst:.2e}");
    let fast = field.skipping(GridSettings::default());
    let (mismatched, worst) = compare("skipping", &trace(&fast, &cam, &settings), &reference);
    eprintln!("skipping: {mismatched} of 256 pixels disagree on hit/miss, worst hit distance {worst:.2e}");
    // The tracer stops within eps = 1e-5 of the surface (in the field's units) and Newton-steps from there, so a
    // hit lies within ~eps / (|grad d| cos) of the crossing; 1e-3 (the W6 goal) allows |grad d| cos down to 0.01.
    assert!(worst <= 1e-3, "hit {worst} from the reference");
    // On this sparse subset no pixel is allowed to disagree.
    assert_eq!(mismatched, 0, "hit masks differ");
}

/// Pixel coordinates `(u, v)` of `q` in `cam` (pixel `(i, j)`'s centre is at `(i + 0.5, j + 0.5)`), `None` behind.
fn project(cam: &Camera, q: Vec3) -> Option<(f32, f32)> {
    // q - eye = lambda (corner + u du + v dv): the inverse of the matrix [du dv corner] by cross products.
    let (a, b, c) = (cam.du, cam.dv, cam.corner);
    let det = a.dot(&b.cross(&c));
    let r = q - cam.eye;
    let (cu, cv, cw) = (b.cross(&c).dot(&r) / det, c.cross(&a).dot(&r) / det, a.cross(&b).dot(&r) / det);
    (cw > 1e-6).then(|| (cu / cw, cv / cw))
}

/// The pixels whose centres some triangle of `mesh` covers.
fn silhouette(cam: &Camera, mesh: &nsr_render::mesh::Mesh) -> Vec<bool> {
    let (w, h) = (cam.width, cam.height);
    let mut mask = vec![false; w * h];
    for tri in &mesh.triangles {
        let Some(p) = tri.iter().map(|&v| project(cam, mesh.vertices[v as usize])).collect::<Option<Vec<_>>>() else {
            continue;
        };
        let edge = |a: (f32, f32), b: (f32, f32), x: f32, y: f32| (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0);
        let area = edge(p[0], p[1], p[2].0, p[2].1);
        if area == 0.0 {
            continue;
        }
        let (u0, u1) = (p.iter().map(|q| q.0).fold(f32::MAX, f32::min), p.iter().map(|q| q.0).fold(f32::MIN, f32::max));
        let (v0, v1) = (p.iter().map(|q| q.1).fold(f32::MAX, f32::min), p.iter().map(|q| q.1).fold(f32::MIN, f32::max));
        let cols = (u0 - 0.5).ceil().max(0.0) as usize..((u1 - 0.5).floor() + 1.0).clamp(0.0, w as f32) as usize;
        for j in (v0 - 0.5).ceil().max(0.0) as usize..((v1 - 0.5).floor() + 1.0).clamp(0.0, h as f32) as usize {
            for i in cols.clone() {
                let (x, y) = (i as f32 + 0.5, j as f32 + 0.5);
                let e = [edge(p[1], p[2], x, y), edge(p[2], p[0], x, y), edge(p[0], p[1], x, y)];
                if e.iter().all(|&e| e * area >= 0.0) {
                    mask[j * w + i] = true;
                }
            }
        }
    }
    mask
}

/// Pixels away from the silhouette's edge where `traced` and `mesh` disagree.
fn off_edge_mismatches(cam: &Camera, traced: &[bool], mesh: &[bool]) -> Vec<(usize, usize)> {
    let (w, h) = (cam.width, cam.height);
    // A pixel is on the edge when one of its 8 neighbours differs from it in the mesh mask: the pixels on both
    // sides of the silhouette line, which a half-pixel shift of that line can flip.
    let edge = |i: usize, j: usize| {
        let m = mesh[j * w + i];
        (j.saturating_sub(1)..(j + 2).min(h))
            .any(|y| (i.saturating_sub(1)..(i + 2).min(w)).any(|x| mesh[y * w + x] != m))
    };
    (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .filter(|&(i, j)| traced[j * w + i] != mesh[j * w + i] && !edge(i, j))
        .collect()
}

#[test]
fn hit_mask_matches_the_mesh_silhouette() {
    let field = bunny();
    let fast = field.skipping(GridSettings::default());
    // Marching cubes at 96 cells over the ~1.9-wide bounds puts vertices within a cell (0.02) of the zero set;
    // at 64 x 64 a pixel spans 3 * (2 / f) / 64 ~ 0.047 at the bunny's distance, so the mesh silhouette is within
    // half a pixel of the network's, and only pixels next to the silhouette's edge may differ.
    let mesh = extract_mesh(&field, 96).unwrap();
    let settings = TraceSettings::default();
    // All 20 turntable views: the rays that used to leave holes (grazing the surface where the network is flat
    // along them) are a handful per view, in different views.
    for (view, cam) in Turntable::POINT_CLOUD.cameras(64, 64).unwrap().into_iter().enumerate() {
        let mesh_mask = silhouette(&cam, &mesh);
        let frac = |m: &[bool]| m.iter().filter(|&&b| b).count() as f64 / m.len() as f64;
        assert!(frac(&mesh_mask) > 0.02, "the view shows the bunny");
        let img = trace(&fast, &cam, &settings);
        let ran_out = img.iterations.iter().zip(&img.t).filter(|(i, t)| **i >= 64 && !t.is_finite()).count();
        let bad = off_edge_mismatches(&cam, &img.mask(), &mesh_mask);
        let plain = if view % 7 == 0 {
            // The network alone, for comparison (reported, not checked): it leaves dozens of holes per view.
            let plain = trace(&field, &cam, &settings).mask();
            format!(
                "plain trace {:.2}% with {} off-edge mismatches; ",
                100.0 * frac(&plain),
                off_edge_mismatches(&cam, &plain, &mesh_mask).len()
            )
        } else {
            String::new()
        };
        eprintln!(
            "view {view}: mesh silhouette {:.2}% of pixels; {plain}skipping {:.2}% with {} ({ran_out} rays ran out of \
             iterations): {bad:?}",
            100.0 * frac(&mesh_mask),
            100.0 * frac(&img.mask()),
            bad.len()
        );
        // No speckle: away from the silhouette's edge, every pixel agrees with the mesh.
        assert!(bad.is_empty(), "view {view}: off-edge mismatches (holes or specks) at {bad:?}");
    }
}
