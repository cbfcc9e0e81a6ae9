"""Reference SSIM values for train/tests/eval.rs (`ssim_matches_skimage`).

Run: ~/torchenv/bin/python train/tests/data/ssim_reference.py
(scikit-image 0.26.0, scipy 1.17.1, numpy 2.4.6 made the committed numbers.)

The test images are built from integer arithmetic only, and every value is a multiple of 1/2048, so the f32 images
the Rust test builds and the float64 arrays here hold exactly the same numbers.
"""

import numpy as np
from skimage.metrics import structural_similarity

MASK = 0xFFFFFFFF


def hash32(i, j, c, seed):
    x = (i * 73856093) ^ (j * 19349663) ^ (c * 83492791) ^ (seed * 2654435761)
    x &= MASK
    x ^= x >> 13
    x = (x * 0x5BD1E995) & MASK
    x ^= x >> 15
    return x


def image(w, h, f):
    return np.array([[[f(i, j, c) for c in range(3)] for i in range(w)] for j in range(h)], dtype=np.float64)


def noise(w, h, seed):
    return image(w, h, lambda i, j, c: (hash32(i, j, c, seed) >> 24) / 256)


def smooth(w, h):
    return image(w, h, lambda i, j, c: ((4 * i + 3 * j + 40 * c) % 256) / 256)


def noisy(w, h, seed):
    s, n = smooth(w, h), noise(w, h, seed)
    return np.clip(s + (n - 0.5) / 8, 0.0, 1.0)


def halves(w, h, shift):
    return image(w, h, lambda i, j, c: 0.25 if i < w // 2 + shift else 0.75 - 0.125 * c)


CASES = [
    ("noise_vs_noise", noise(32, 24, 1), noise(32, 24, 2)),
    ("smooth_vs_noisy", smooth(32, 24), noisy(32, 24, 3)),
    ("contrast", 0.5 * noise(17, 40, 4) + 0.25, noise(17, 40, 4)),
    ("window_sized", noise(11, 11, 5), smooth(11, 11)),
    ("edge_shifted", halves(20, 20, 0), halves(20, 20, 1)),
]

for name, a, b in CASES:
    v = structural_similarity(
        a, b, channel_axis=2, data_range=1.0, gaussian_weights=True, sigma=1.5, use_sample_covariance=False
    )
    print(f"{name}: {float(v)!r}")
