"""Fail if freshly generated fixtures drift from the committed ones: `check_drift.py COMMITTED NEW`.

The pinned tools are deterministic, so two runs should agree to float32 storage. Allowed: hit distances and
other lengths within 1e-6 (1 + |x|) (about 8 float32 ulps at the scenes' distances, 20x below the smallest
per-pixel test tolerance, 2 eps), unit vectors and colours within 1e-6, and hit/miss differences only at
near-silhouette pixels (margin <= delta_mesh + 1e-5, the band of the Rust tests). Anything else means the
scripts or tools changed what the committed references say, and the fixtures must be regenerated and reviewed.
"""

import json
import sys
from pathlib import Path

import numpy as np

LENGTHS = ["t_exact", "t_trimesh", "t_mitsuba", "depth_mitsuba", "margin", "crease", "position_mitsuba"]
UNIT = ["normal_mitsuba", "sh_normal_mitsuba", "colour_mitsuba"]


def compare_view(old_dir, new_dir):
    problems = []
    note = json.loads((old_dir / "note.json").read_text())
    margin = np.load(old_dir / "margin.npy").astype(np.float64)
    band = margin <= note["delta_mesh"] + 1e-5
    worst = {}
    for name in LENGTHS + UNIT:
        a = np.load(old_dir / f"{name}.npy").astype(np.float64)
        b = np.load(new_dir / f"{name}.npy").astype(np.float64)
        if a.shape != b.shape:
            problems.append(f"{name}: shape {a.shape} -> {b.shape}")
            continue
        miss_a = ~np.isfinite(a) | (a == 0) if name == "depth_mitsuba" else ~np.isfinite(a)
        miss_b = ~np.isfinite(b) | (b == 0) if name == "depth_mitsuba" else ~np.isfinite(b)
        pix_band = band if a.ndim == 2 else band[..., None]
        flips = (miss_a != miss_b) & ~pix_band
        if flips.any():
            problems.append(f"{name}: {int(flips.sum())} hit/miss changes outside the near-silhouette band")
        both = ~miss_a & ~miss_b
        tol = 1e-6 * (1 + np.abs(a)) if name in LENGTHS else 1e-6
        diff = np.abs(a - b)
        over = both & (diff > tol)
        worst[name] = float(diff[both].max()) if both.any() else 0.0
        if over.any():
            problems.append(f"{name}: {int(over.sum())} values moved, by up to {diff[over].max():.3g}")
    return problems, worst


def main():
    np.seterr(invalid="ignore")  # inf - inf at missed pixels, which the masks exclude
    old_root, new_root = Path(sys.argv[1]), Path(sys.argv[2])
    views = sorted(p.parent.name for p in old_root.glob("*/note.json"))
    new_views = sorted(p.parent.name for p in new_root.glob("*/note.json"))
    if views != new_views:
        print(f"view sets differ: committed {views}, new {new_views}")
        sys.exit(1)
    failed = 0
    for v in views:
        problems, worst = compare_view(old_root / v, new_root / v)
        status = "ok" if not problems else "DRIFT"
        largest = max(worst.values()) if worst else 0.0
        print(f"{v:<16} {status:<5} largest change {largest:.3g}" + "".join(f"\n    {p}" for p in problems))
        failed += bool(problems)
    print(f"fixture drift: {len(views) - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
