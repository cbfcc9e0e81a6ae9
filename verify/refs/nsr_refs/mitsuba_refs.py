"""Mitsuba 3 references: ray_intersect on our own pixel-centre rays, and renders through Mitsuba's camera.

Pitfalls handled here (measured on 3.9.1): the `depth` AOV is measured from the near-clip point, not the eye;
a jittered sampler moves samples off the pixel centre, so the sampler is `stratified` with `jitter: false` and
one sample (which lands on the centre) with a box filter of radius 0.5; Mitsuba's camera frame has +x to the
image's left and looks along +z, so a NeRF (OpenGL) camera-to-world matrix gets its x and z columns negated.
Images are returned as arrays, never written as EXR (3.9.1's EXR writer can deadlock).
"""

import math

import numpy as np

import mitsuba as mi


def pick_variant():
    """`llvm_ad_rgb` needs Debian's libllvm19 (older LLVMs crash or abort); `scalar_rgb` works everywhere."""
    import ctypes.util
    import glob

    have19 = bool(glob.glob("/usr/lib/*/libLLVM-19*.so*") or glob.glob("/usr/lib/llvm-19/lib/libLLVM*.so*"))
    variant = "llvm_ad_rgb" if have19 and ctypes.util.find_library("LLVM-19") is not None else "scalar_rgb"
    mi.set_variant(variant)
    return variant


def build_scene(meshes, albedo, to_light, sensor=None, integrator=None):
    """One Mitsuba mesh per primitive (shading normals: the exact vertex normals, or the face normal)."""
    objects = {"type": "scene"}
    for k, (verts, faces, normals) in enumerate(meshes):
        m = mi.Mesh(f"prim{k}", len(verts), len(faces), has_vertex_normals=normals is not None)
        params = mi.traverse(m)
        params["vertex_positions"] = np.asarray(verts, dtype=np.float32).ravel()
        params["faces"] = np.asarray(faces, dtype=np.uint32).ravel()
        if normals is not None:
            params["vertex_normals"] = np.asarray(normals, dtype=np.float32).ravel()
        params.update()
        m.set_bsdf(mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": list(albedo)}}))
        objects[f"prim{k}"] = m
    # Irradiance pi on a surface facing the light: a diffuse BSDF then gives albedo * cos exactly.
    objects["sun"] = {"type": "directional", "direction": [-c for c in to_light],
                      "irradiance": {"type": "rgb", "value": [math.pi] * 3}}
    if sensor is not None:
        objects["sensor"] = sensor
    if integrator is not None:
        objects["integrator"] = integrator
    return mi.load_dict(objects)


def intersect(scene, origins, dirs):
    """First hits of our own rays: t (inf where missed), shading normal, geometric normal (zero where missed)."""
    n = len(origins)
    t = np.full(n, np.inf, dtype=np.float64)
    sh = np.zeros((n, 3))
    geo = np.zeros((n, 3))
    for k in range(n):
        si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*origins[k]), mi.Vector3f(*dirs[k])))
        if si.is_valid():
            t[k] = si.t
            sh[k] = np.array(si.sh_frame.n)
            geo[k] = np.array(si.n)
    return t, sh, geo


def shadowed(scene, points, normals, to_light, offset=1e-4):
    """Which lit points (n . l > 0) would a shadow ray towards the light find blocked."""
    out = np.zeros(len(points), dtype=bool)
    l = mi.Vector3f(*to_light)
    for k in range(len(points)):
        if np.dot(normals[k], to_light) <= 0:
            continue
        o = points[k] + offset * normals[k]
        out[k] = bool(scene.ray_test(mi.Ray3f(mi.Point3f(*o), l)))
    return out


def sensor(cam, width, height, near_clip):
    """A Mitsuba perspective sensor reproducing our camera, sampling exactly one ray per pixel centre."""
    if cam["kind"] == "nerf":
        c2w = np.asarray(cam["c2w"], dtype=np.float64) @ np.diag([-1.0, 1.0, -1.0, 1.0])
        to_world = mi.ScalarTransform4f(c2w.tolist())
        # camera_angle_x spans the width.
        fov, axis = math.degrees(cam["camera_angle_x"]), "x"
    else:
        up = cam.get("up_vector", cam.get("up"))
        to_world = mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"], up=up)
        # tan(half-FOV) = 1 / f across the shorter side.
        fov, axis = math.degrees(2 * math.atan(1.0 / cam["focal"])), "smaller"
    return {
        "type": "perspective", "to_world": to_world, "fov": fov, "fov_axis": axis,
        "near_clip": near_clip, "far_clip": 1000.0,
        "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
        "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb",
                 "rfilter": {"type": "box"}, "sample_border": False},
    }


def render_aovs(meshes, albedo, to_light, cam, width, height, near_clip):
    """Depth (from the near-clip point), shading normal and position AOVs through Mitsuba's own camera."""
    integ = {"type": "aov", "aovs": "dd:depth,nn:sh_normal,pp:position"}
    scene = build_scene(meshes, albedo, to_light, sensor(cam, width, height, near_clip), integ)
    img = np.array(mi.render(scene, spp=1), dtype=np.float64)
    names = list(scene.integrator().aov_names())
    col = {n: k for k, n in enumerate(names)}
    depth = img[..., col["dd.T"]] if "dd.T" in col else img[..., col[names[0]]]
    normal = img[..., [col["nn.X"], col["nn.Y"], col["nn.Z"]]]
    position = img[..., [col["pp.X"], col["pp.Y"], col["pp.Z"]]]
    return depth, normal, position, names


def render_colour(meshes, albedo, to_light, cam, width, height, near_clip):
    """Direct light only: one emitter sample (the delta light: exact), no BSDF samples, no indirect light."""
    integ = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
    scene = build_scene(meshes, albedo, to_light, sensor(cam, width, height, near_clip), integ)
    return np.array(mi.render(scene, spp=1), dtype=np.float64)
