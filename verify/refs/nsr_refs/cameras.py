"""Rays through exact pixel centres, in the toolkit's camera conventions (SPEC section 2), float64.

Pixel (i, j) is column i from the left and row j from the top; rays are returned row-major (index j W + i).
"""

import json
import math

import numpy as np


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def look_at_rays(eye, target, up, focal, width, height):
    """forward = target - eye; right = forward x up; cam_up = right x forward (all unit).

    With s = min(W, H): x_ndc = (2(i + 0.5) - W) / s, y_ndc = (H - 2(j + 0.5)) / s and
    dir = normalize(forward + x_ndc / f right + y_ndc / f cam_up).
    """
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    forward = _unit(target - eye)
    right = _unit(np.cross(forward, up))
    cam_up = np.cross(right, forward)
    s = min(width, height)
    j, i = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    x = (2 * (i + 0.5) - width) / s
    y = (height - 2 * (j + 0.5)) / s
    d = forward + (x / focal)[..., None] * right + (y / focal)[..., None] * cam_up
    d = _unit(d.reshape(-1, 3))
    return np.broadcast_to(eye, d.shape).copy(), d


def surround_eye(frame, n, radius, up):
    """Turntable eye for frame k of n: t = 2 pi k / n; up z: (cos(t + pi/2) R, sin(t + pi/2) R, 2)."""
    t = 2 * math.pi * frame / n + math.pi / 2
    if up == "z":
        return [math.cos(t) * radius, math.sin(t) * radius, 2.0], [0.0, 0.0, 1.0]
    return [math.cos(t) * radius, 1.0, -math.sin(t) * radius], [0.0, 1.0, 0.0]


def nerf_rays(c2w, camera_angle_x, width, height):
    """focal = W / (2 tan(angle / 2)); dir = R ((i + 0.5 - W/2) / focal, -(j + 0.5 - H/2) / focal, -1)."""
    c2w = np.asarray(c2w, dtype=np.float64)
    focal = 0.5 * width / math.tan(0.5 * camera_angle_x)
    j, i = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    local = np.stack([(i + 0.5 - width / 2) / focal, -(j + 0.5 - height / 2) / focal, -np.ones_like(i, float)], -1)
    d = local.reshape(-1, 3)
    d = d[:, 0:1] * c2w[:3, 0] + d[:, 1:2] * c2w[:3, 1] + d[:, 2:3] * c2w[:3, 2]
    d = _unit(d)
    return np.broadcast_to(c2w[:3, 3], d.shape).copy(), d


def resolve(view, data_dir):
    """The view's camera with every parameter made explicit (what the JSON note records and Rust rebuilds)."""
    cam = dict(view["camera"])
    kind = cam["kind"]
    if kind == "surround":
        eye, up = surround_eye(cam["frame"], cam["frames"], cam["radius"], cam["up"])
        cam.update({"eye": eye, "target": [0.0, 0.0, 0.0], "up_vector": up})
    elif kind == "nerf":
        with open(f"{data_dir}/{cam['transforms']}") as fh:
            meta = json.load(fh)
        frame = meta["frames"][cam["frame"]]
        cam.update({"camera_angle_x": float(meta["camera_angle_x"]), "c2w": frame["transform_matrix"],
                    "file_path": frame["file_path"]})
    elif kind != "look_at":
        raise ValueError(f"unknown camera kind {kind}")
    return cam


def rays(cam, width, height):
    if cam["kind"] == "nerf":
        return nerf_rays(cam["c2w"], cam["camera_angle_x"], width, height)
    up = cam.get("up_vector", cam.get("up"))
    return look_at_rays(cam["eye"], cam["target"], up, cam["focal"], width, height)


def forward(cam):
    """Unit optical axis (Mitsuba measures its depth AOV from the near-clip plane across this axis)."""
    if cam["kind"] == "nerf":
        return -np.asarray(cam["c2w"], dtype=np.float64)[:3, 2]
    return _unit(np.asarray(cam["target"], float) - np.asarray(cam["eye"], float))
