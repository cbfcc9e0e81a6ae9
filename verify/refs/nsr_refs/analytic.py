"""Closed-form answers per ray, float64: the exact first hit and how close each ray comes to a tangency.

Rays are sampled densely inside the scene's bounding box. The SDF is 1-Lipschitz, so between samples dt apart
it can dip at most dt / 2 below the lower neighbour: every sampled local minimum below 2 dt is refined by a
golden-section search on its bracket (quadratic near smooth tangencies, V-shaped at a box's edges alike), and a
refined minimum <= 0 is a hit that fell between samples. The first sign change is bisected to 1e-13. The
`margin` of a ray is the smallest |sdf| at a tangency that decides its first hit: a local minimum before the hit
(a ray that grazes, or misses by that much) or the deepest point of the first inside run (a ray that barely
enters). A surface moved by less than the margin cannot change whether, or roughly where, the ray first hits;
rays with a small margin are the near-silhouette rays of the tests.
"""

import numpy as np

GOLD = (np.sqrt(5.0) - 1.0) / 2.0


def _box_interval(o, d, lo, hi):
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        a = (lo - o) * inv
        b = (hi - o) * inv
    t0 = np.nanmax(np.minimum(a, b), axis=1)
    t1 = np.nanmin(np.maximum(a, b), axis=1)
    return np.maximum(t0, 0.0), t1


def _golden_min(f, a, b, iters=80):
    """Minimum of a unimodal f on [a, b] per element: (argmin, min)."""
    c = b - GOLD * (b - a)
    d = a + GOLD * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        d_new = np.where(left, c, a + GOLD * (b - a))
        c_new = np.where(left, b - GOLD * (b - a), d)
        fd_new = np.where(left, fc, np.nan)
        fc_new = np.where(left, np.nan, fd)
        c, d = c_new, d_new
        need_c = np.isnan(fc_new)
        need_d = np.isnan(fd_new)
        fc = np.where(need_c, f(c), fc_new)
        fd = np.where(need_d, f(d), fd_new)
    t = 0.5 * (a + b)
    return t, f(t)


def _bisect(f, a, b, iters=60):
    """First crossing in [a, b] with f(a) > 0 >= f(b)."""
    for _ in range(iters):
        mid = 0.5 * (a + b)
        inside = f(mid) <= 0
        b = np.where(inside, mid, b)
        a = np.where(inside, a, mid)
    return 0.5 * (a + b)


def trace(scene, origins, dirs, lo, hi, samples=4096, chunk=256):
    """Per ray: exact hit distance (inf if none), margin (inf if no tangency in reach)."""
    n = len(origins)
    t_hit = np.full(n, np.inf)
    margin = np.full(n, np.inf)
    t0, t1 = _box_interval(origins, dirs, lo, hi)
    live = np.nonzero(t1 > t0)[0]
    u = np.linspace(0.0, 1.0, samples)
    for c in range(0, len(live), chunk):
        idx = live[c:c + chunk]
        m = len(idx)
        o, d = origins[idx], dirs[idx]
        ts = t0[idx, None] + (t1 - t0)[idx, None] * u[None, :]  # (m, K)
        dt = (t1 - t0)[idx] / (samples - 1)
        pts = o[:, None, :] + ts[..., None] * d[:, None, :]
        s = scene.sdf(pts.reshape(-1, 3)).reshape(ts.shape)
        inside = s <= 0
        has_hit = inside.any(axis=1)
        k_hit = np.where(has_hit, np.argmax(inside, axis=1), samples)
        k = np.arange(samples)[None, :]

        # Sampled local minima before the first hit that could hide a crossing or a small margin.
        lmin = np.zeros_like(s, dtype=bool)
        lmin[:, 1:-1] = (s[:, 1:-1] <= s[:, :-2]) & (s[:, 1:-1] <= s[:, 2:])
        cand = lmin & (k < k_hit[:, None]) & (s < 2 * dt[:, None])
        cr, ck = np.nonzero(cand)
        first_t = np.full(m, np.inf)
        if len(cr):
            oc, dc = o[cr], d[cr]

            def fc(t, oc=oc, dc=dc):
                return scene.sdf(oc + t[:, None] * dc)

            tmin, vmin = _golden_min(fc, ts[cr, ck - 1], ts[cr, ck + 1])
            np.minimum.at(margin, idx[cr], np.abs(vmin))
            hidden = vmin <= 0
            if hidden.any():
                th = _bisect(lambda t: scene.sdf(oc[hidden] + t[:, None] * dc[hidden]),
                             ts[cr[hidden], ck[hidden] - 1], tmin[hidden])
                np.minimum.at(first_t, cr[hidden], th)

        # Deepest point of the first sampled inside run, refined on its bracket.
        out_after = ~inside & (k > k_hit[:, None])
        run_end = np.where(out_after.any(axis=1), np.argmax(out_after, axis=1), samples)
        in_run = (k >= k_hit[:, None]) & (k < run_end[:, None])
        kmin = np.where(in_run, s, np.inf).argmin(axis=1)
        hr = np.nonzero(has_hit)[0]
        if len(hr):
            lo_k = np.clip(kmin[hr] - 1, 0, samples - 1)
            hi_k = np.clip(kmin[hr] + 1, 0, samples - 1)
            oh, dh = o[hr], d[hr]
            _, deep = _golden_min(lambda t: scene.sdf(oh + t[:, None] * dh), ts[hr, lo_k], ts[hr, hi_k])
            deep = np.minimum(deep, s[hr, kmin[hr]])
            # Only when this run holds the first hit (no hidden crossing before it).
            first_run = ~np.isfinite(first_t[hr])
            margin[idx[hr[first_run]]] = np.minimum(margin[idx[hr[first_run]]], np.abs(deep[first_run]))
            kh = k_hit[hr]
            start = kh > 0
            tb = np.full(len(hr), np.inf)
            tb[start] = _bisect(lambda t: scene.sdf(oh[start] + t[:, None] * dh[start]),
                                ts[hr[start], kh[start] - 1], ts[hr[start], kh[start]])
            tb[~start] = ts[hr[~start], 0]  # inside at the box entry: cannot happen for a camera outside
            first_t[hr] = np.minimum(first_t[hr], tb)
        t_hit[idx] = first_t
    return t_hit, margin
