"""Regenerate the verification fixtures: per-pixel first hits, normals, depth and colour from trimesh+embree and
Mitsuba 3 on finely tessellated analytic scenes, plus closed-form answers and the tessellation error bounds.

Run through `verify/refs/regenerate.sh` (it makes the pinned venv first). Views and scenes: scenes.json.
Every view writes `<out>/<view>/*.npy` (float32, row-major, row 0 at the top, inf where a ray misses) and
`<out>/<view>/note.json` (script, versions, parameters, bounds and the measured errors).
"""

import argparse
import importlib.metadata as md
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))

from nsr_refs import analytic, cameras, geometry  # noqa: E402
from nsr_refs import mitsuba_refs as mr  # noqa: E402

U = 2.0**-24  # float32 unit roundoff
# Mitsuba intersects in float32: rounding the ray, the vertices and the intersection arithmetic each move t by a
# few ulp of the coordinates' magnitude (|o| + t), divided by |cos| across the surface. The Rust tests apply
# MITSUBA_ULPS * U * (|o| + t) / |cos|; this script checks every pixel against it.
MITSUBA_ULPS = 16
COS_CHECK = 0.1  # "away from grazing" statistics use |cos incidence| > 0.1


def versions():
    pkgs = ["mitsuba", "drjit", "numpy", "trimesh", "embreex", "rtree", "scipy"]
    out = {p: md.version(p) for p in pkgs}
    out["python"] = sys.version.split()[0]
    return out


def stats(x):
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return {"count": 0}
    return {"count": int(x.size), "max": float(x.max()), "mean": float(x.mean()), "median": float(np.median(x))}


class SceneRefs:
    """Everything about a scene that its views share: tessellation, bounds, ray casters."""

    def __init__(self, name, spec, albedo):
        t0 = time.time()
        self.name, self.spec = name, spec
        self.scene = geometry.Scene(spec)
        self.meshes = self.scene.meshes()
        self.tess = [geometry.tessellation_error(p) for p in self.scene.prims]
        self.delta = max(t["delta_mesh"] for t in self.tess)
        self.delta_normal = max(t["max_normal_angle_rad"] for t in self.tess)
        self.check_disjoint()
        verts = np.concatenate([v for v, _, _ in self.meshes])
        self.lo, self.hi = verts.min(axis=0) - 0.01, verts.max(axis=0) + 0.01
        tm = trimesh.util.concatenate([trimesh.Trimesh(v, f, process=False) for v, f, _ in self.meshes])
        self.trimesh = RayMeshIntersector(tm)
        self.tm_face_normals = np.asarray(tm.face_normals)
        self.albedo = albedo
        # The light plays no part in ray_intersect / ray_test; renders build their own scene with the view's light.
        self.mitsuba = mr.build_scene(self.meshes, albedo, [0.0, 0.0, 1.0])
        print(f"[{name}] tessellated in {time.time() - t0:.1f} s: delta {self.delta:.3g}", flush=True)

    def check_disjoint(self):
        """The union's SDF is the minimum only if no two primitives overlap (no creases between them)."""
        for a, (va, _, _) in enumerate(self.meshes):
            for b, prim in enumerate(self.scene.prims):
                if a != b and prim.sdf(va).min() <= 10 * self.delta:
                    raise ValueError(f"{self.name}: primitives {a} and {b} touch")

    def first_hits(self, origins, dirs):
        loc, ray, tri = self.trimesh.intersects_location(origins, dirs, multiple_hits=False)
        t = np.full(len(origins), np.inf)
        n = np.zeros((len(origins), 3))
        t[ray] = np.linalg.norm(loc - origins[ray], axis=1)
        n[ray] = self.tm_face_normals[tri]
        return t, n


def make_view(refs, view, cam, near_clip, out_dir, meta):
    w, h = view["width"], view["height"]
    to_light = np.asarray(view["to_light"], dtype=np.float64)
    to_light /= np.linalg.norm(to_light)
    o, d = cameras.rays(cam, w, h)
    t_exact, margin = analytic.trace(refs.scene, o, d, refs.lo, refs.hi)
    hit_exact = np.isfinite(t_exact)
    p_exact = o + np.where(hit_exact, t_exact, 0.0)[:, None] * d
    crease = np.full(len(o), np.inf)
    if hit_exact.any():
        crease[hit_exact] = refs.scene.crease_distance(p_exact[hit_exact])
    n_exact = np.zeros_like(o)
    if hit_exact.any():
        n_exact[hit_exact] = refs.scene.normal(p_exact[hit_exact])

    t_tm, _ = refs.first_hits(o, d)
    t_mi, n_mi, n_mi_geo = mr.intersect(refs.mitsuba, o, d)
    depth, n_aov, pos_aov, aov_names = mr.render_aovs(refs.meshes, refs.albedo, to_light, cam, w, h, near_clip)
    colour = mr.render_colour(refs.meshes, refs.albedo, to_light, cam, w, h, near_clip)

    delta = refs.delta
    hit_tm, hit_mi = np.isfinite(t_tm), np.isfinite(t_mi)
    near = margin <= delta
    cos_mi = np.abs(np.sum(n_mi_geo * d, axis=1))
    both = hit_tm & hit_exact
    cos_ok = both & (np.abs(np.sum(n_exact * d, axis=1)) > COS_CHECK)
    p_tm = o + np.where(hit_tm, t_tm, 0.0)[:, None] * d
    sdf_at_tm = np.abs(refs.scene.sdf(p_tm[hit_tm])) if hit_tm.any() else np.zeros(0)
    problems = []
    # trimesh refines hits in float64: allow its rounding on top of the tessellation bound.
    if sdf_at_tm.size and sdf_at_tm.max() > delta + 1e-12:
        problems.append(f"mesh hit {sdf_at_tm.max():.3g} from the surface exceeds delta {delta:.3g}")
    flips = (hit_tm != hit_exact) & ~near
    if flips.any():
        problems.append(f"{int(flips.sum())} mesh/exact hit-mask differences away from the silhouette band")
    mm = hit_mi & hit_tm
    ratio = np.abs(t_mi[mm] - t_tm[mm]) * np.maximum(cos_mi[mm], 1e-6) / (U * (np.linalg.norm(o[mm], axis=1)
                                                                                 + t_tm[mm]))
    if ratio.size and ratio.max() > MITSUBA_ULPS:
        problems.append(f"Mitsuba vs trimesh t differ by {ratio.max():.1f} ulps-over-cos > {MITSUBA_ULPS}")
    mi_flips = (hit_mi != hit_tm) & ~near
    if mi_flips.any():
        problems.append(f"{int(mi_flips.sum())} Mitsuba/trimesh mask differences away from the silhouette band")
    # Depth AOV -> distance from the eye: add the near-clip offset near_clip / (d . forward).
    fw = cameras.forward(cam)
    depth_flat = depth.reshape(-1)
    hit_aov = depth_flat > 0
    t_aov = np.where(hit_aov, depth_flat + near_clip / (d @ fw), np.inf)
    lit = hit_mi & (np.sum(n_mi * to_light, axis=1) > 0)
    shadow = mr.shadowed(refs.mitsuba, o + np.where(hit_mi, t_mi, 0)[:, None] * d, n_mi_geo, to_light)
    aa = hit_aov & hit_mi
    aov_ratio = np.abs(t_aov[aa] - t_mi[aa]) * np.maximum(cos_mi[aa], 1e-6) / (
        U * (np.linalg.norm(o[aa], axis=1) + t_mi[aa]))
    if aov_ratio.size and aov_ratio.max() > 2 * MITSUBA_ULPS:
        problems.append(f"depth AOV vs ray_intersect differ by {aov_ratio.max():.1f} ulps-over-cos")
    # Our renderer has no shadows: the shadowed lit pixels (ray_test towards the light) are stored, and the tests
    # zero our colour there. Views of convex shapes have none; the composed scene's objects shade each other.
    lambert = refs.albedo * np.maximum(0.0, n_aov.reshape(-1, 3) @ to_light)[:, None] * (1.0 - shadow)[:, None]
    lambert[~hit_aov] = 0.0
    colour_model_err = np.abs(colour.reshape(-1, 3) - lambert)

    note = {
        "script": "verify/refs/make_fixtures.py",
        "regenerate": "verify/refs/regenerate.sh",
        "versions": meta["versions"],
        "mitsuba_variant": meta["variant"],
        "view": view["name"],
        "scene": refs.name,
        "primitives": [p.describe() for p in refs.scene.prims],
        "tessellation": refs.tess,
        "delta_mesh": delta,
        "delta_normal_rad": refs.delta_normal,
        "curvature_max": refs.scene.curvature,
        "mitsuba_ulps": MITSUBA_ULPS,
        "width": w,
        "height": h,
        "camera": cam,
        "near_clip": near_clip,
        "light": {
            "model": "colour = albedo * max(0, n_shading . to_light), 0 where shadowed: Mitsuba `direct` integrator "
                     "(1 emitter sample, 0 BSDF samples, no indirect light), `diffuse` BSDF, `directional` emitter "
                     "of irradiance pi; shadowed lit pixels (ray_test towards the light) are in shadow_mitsuba.npy",
            "to_light": to_light.tolist(),
            "albedo": list(refs.albedo),
            "ambient": 0.0,
        },
        "files": {
            "t_exact.npy": "closed-form first-hit distance from the eye (float64 bisection), inf = miss",
            "margin.npy": "closed-form |sdf| at the tangency that decides the ray's first hit "
                          "(inf = none within 2 sample steps)",
            "crease.npy": "closed-form distance from the exact hit to the nearest sharp edge (inf = none)",
            "t_trimesh.npy": "trimesh 5.2.5 + embree first-hit distance on the mesh, float64-refined",
            "t_mitsuba.npy": "Mitsuba scene.ray_intersect distance on our pixel-centre rays",
            "normal_mitsuba.npy": "Mitsuba shading normal (interpolated exact vertex normals) at those hits, HxWx3",
            "depth_mitsuba.npy": "Mitsuba depth AOV through its perspective sensor: t - near_clip / (d . forward), "
                                 "0 = miss",
            "sh_normal_mitsuba.npy": "Mitsuba sh_normal AOV through its sensor, HxWx3, 0 = miss",
            "position_mitsuba.npy": "Mitsuba position AOV through its sensor, HxWx3, 0 = miss",
            "colour_mitsuba.npy": "Mitsuba linear RGB under the light model above, HxWx3",
            "shadow_mitsuba.npy": "1 where a visible lit point's shadow ray is blocked (ray_test), else 0",
        },
        "measured": {
            "exact_hits": int(hit_exact.sum()),
            "near_silhouette_pixels (margin <= delta_mesh)": int(near.sum()),
            "sdf_at_trimesh_hits": stats(sdf_at_tm),
            "trimesh_vs_exact_dt": stats(np.abs(t_tm - t_exact)[both]),
            "trimesh_vs_exact_dt_cos_gt_0.1": stats(np.abs(t_tm - t_exact)[cos_ok]),
            "trimesh_vs_exact_mask_differences": int((hit_tm != hit_exact).sum()),
            "mitsuba_vs_trimesh_dt": stats(np.abs(t_mi - t_tm)[mm]),
            "mitsuba_vs_trimesh_ulps_over_cos": stats(ratio),
            "mitsuba_vs_trimesh_mask_differences": int((hit_mi != hit_tm).sum()),
            "depth_aov_vs_ray_intersect_dt": stats(np.abs(t_aov - t_mi)[hit_aov & hit_mi]),
            "depth_aov_vs_ray_intersect_ulps_over_cos": stats(aov_ratio),
            "depth_aov_vs_ray_intersect_mask_differences": int((hit_aov != hit_mi).sum()),
            "position_aov_vs_ray_intersect": stats(np.linalg.norm(pos_aov.reshape(-1, 3) - (
                o + np.where(hit_mi, t_mi, 0)[:, None] * d), axis=1)[hit_aov & hit_mi]),
            "mitsuba_normal_vs_exact_rad": stats(np.arccos(np.clip(np.sum(n_mi * n_exact, axis=1), -1, 1))[
                hit_mi & hit_exact & ~near & (crease > 1e-3)]),
            "lit_pixels": int(lit.sum()),
            "shadowed_lit_pixels": int(shadow.sum()),
            "colour_vs_lambert_of_sh_normal_aov": stats(colour_model_err),
            "colour_vs_lambert_pixels_off_by_1e-3": int((colour_model_err.max(axis=1) > 1e-3).sum()),
        },
        "aov_channels": aov_names,
    }
    if problems:
        raise RuntimeError(f"{view['name']}: " + "; ".join(problems))

    vd = out_dir / view["name"]
    vd.mkdir(parents=True, exist_ok=True)
    img = (h, w)
    arrays = {
        "t_exact": t_exact.reshape(img), "margin": margin.reshape(img), "crease": crease.reshape(img),
        "t_trimesh": t_tm.reshape(img), "t_mitsuba": t_mi.reshape(img), "normal_mitsuba": n_mi.reshape(h, w, 3),
        "depth_mitsuba": depth, "sh_normal_mitsuba": n_aov, "position_mitsuba": pos_aov, "colour_mitsuba": colour,
        "shadow_mitsuba": shadow.reshape(img).astype(np.float32),
    }
    for k, v in arrays.items():
        np.save(vd / f"{k}.npy", np.ascontiguousarray(v, dtype=np.float32))
    with open(vd / "note.json", "w") as fh:
        json.dump(note, fh, indent=1)
        fh.write("\n")
    m = note["measured"]
    print(f"  {view['name']}: {m['exact_hits']} hits, mesh dt max {m['trimesh_vs_exact_dt'].get('max', 0):.3g}, "
          f"Mitsuba-trimesh {m['mitsuba_vs_trimesh_dt'].get('max', 0):.3g}, near-silhouette "
          f"{int(near.sum())}, shadowed {int(shadow.sum())}", flush=True)


def main():
    np.seterr(invalid="ignore")  # inf - inf at missed pixels; those are masked out of every statistic
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=REPO / "verify" / "fixtures")
    ap.add_argument("--data", type=Path, default=Path(os.environ.get("NSR_DATA", REPO.parent / "shared" / "data")))
    ap.add_argument("--only", nargs="*", help="view names (default: all)")
    args = ap.parse_args()
    spec = json.loads((HERE / "scenes.json").read_text())
    meta = {"versions": versions(), "variant": mr.pick_variant()}
    print(f"Mitsuba variant {meta['variant']}; writing to {args.out}", flush=True)
    albedo = tuple(spec["albedo"])
    refs = {}
    for view in spec["views"]:
        if args.only and view["name"] not in args.only:
            continue
        name = view["scene"]
        if name not in refs:
            refs[name] = SceneRefs(name, spec["scenes"][name], albedo)
        cam = cameras.resolve(view, args.data)
        make_view(refs[name], view, cam, spec["near_clip"], args.out, meta)


if __name__ == "__main__":
    main()
