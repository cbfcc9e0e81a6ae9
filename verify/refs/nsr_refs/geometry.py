"""Analytic primitives (closed-form SDFs and normals, float64) and their fine tessellations.

Each primitive mirrors one in the Rust `sdf` crate. A primitive lives in its own frame; an optional similarity
transform (uniform scale s, rotation R, translation T) places it: p_world = T + s R p_local, so
sdf_world(p) = s sdf_local(R^T (p - T) / s), which keeps an exact SDF exact.
"""

import numpy as np
import trimesh


def mat_apply(p, m):
    """p @ m for (..., 3) rows and a 3x3 m, spelled out: numpy's BLAS path is ~10x slower for this shape."""
    return p[..., 0:1] * m[0] + p[..., 1:2] * m[1] + p[..., 2:3] * m[2]


def rotation(axis, degrees):
    """Rotation matrix about a unit axis (Rodrigues)."""
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    th = np.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * (k @ k)


class Transform:
    """p_world = translate + scale * rot @ p_local."""

    def __init__(self, spec=None):
        spec = spec or {}
        self.scale = float(spec.get("scale", 1.0))
        self.rot = rotation(spec.get("rotate_axis", [0, 0, 1]), spec.get("rotate_deg", 0.0))
        self.translate = np.asarray(spec.get("translate", [0, 0, 0]), dtype=np.float64)

    def to_local(self, p):
        return mat_apply(p - self.translate, self.rot) / self.scale

    def to_world(self, p):
        return self.translate + self.scale * mat_apply(p, self.rot.T)

    def normal_to_world(self, n):
        return mat_apply(n, self.rot.T)


class Sphere:
    def __init__(self, spec):
        self.c = np.asarray(spec.get("center", [0, 0, 0]), dtype=np.float64)
        self.r = float(spec["radius"])
        self.subdivisions = int(spec.get("subdivisions", 7))
        # |p| - r has Hessian (I - n n^T) / |p|: bounded by 1 / (r - delta) on the mesh.
        self.hessian_bound = 1.0 / (0.99 * self.r)
        self.curvature = 1.0 / self.r

    def sdf(self, p):
        return np.linalg.norm(p - self.c, axis=-1) - self.r

    def normal(self, p):
        d = p - self.c
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def crease_distance(self, p):
        return np.full(p.shape[:-1], np.inf)

    def mesh(self):
        m = trimesh.creation.icosphere(subdivisions=self.subdivisions, radius=1.0)
        v = np.asarray(m.vertices, dtype=np.float64)
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        return self.c + self.r * v, np.asarray(m.faces, dtype=np.int64), v.copy()

    def describe(self):
        return {"type": "sphere", "center": self.c.tolist(), "radius": self.r,
                "tessellation": f"icosphere, {self.subdivisions} subdivisions, vertices on the sphere"}


class Torus:
    """Axis z: distance to the circle of radius `major` in the xy plane, minus `minor`."""

    def __init__(self, spec):
        self.c = np.asarray(spec.get("center", [0, 0, 0]), dtype=np.float64)
        self.R = float(spec["major"])
        self.r = float(spec["minor"])
        self.nu = int(spec.get("segments_major", 768))
        self.nv = int(spec.get("segments_minor", 384))
        # The distance to a circle has Hessian eigenvalues 1/rho (rho = distance to the circle, ~ minor)
        # and (q - R) / (q rho) around the axis, |.| <= 1 / (R - r): their sum bounds the in-plane curvature.
        self.hessian_bound = 1.0 / (0.99 * self.r) + 1.0 / (self.R - self.r)
        self.curvature = 1.0 / self.r

    def sdf(self, p):
        d = p - self.c
        q = np.hypot(d[..., 0], d[..., 1]) - self.R
        return np.hypot(q, d[..., 2]) - self.r

    def normal(self, p):
        d = p - self.c
        rho = np.hypot(d[..., 0], d[..., 1])
        ring = np.stack([d[..., 0] / rho * self.R, d[..., 1] / rho * self.R, np.zeros_like(rho)], axis=-1)
        g = d - ring
        return g / np.linalg.norm(g, axis=-1, keepdims=True)

    def crease_distance(self, p):
        return np.full(p.shape[:-1], np.inf)

    def mesh(self):
        u = np.arange(self.nu) * (2 * np.pi / self.nu)
        v = np.arange(self.nv) * (2 * np.pi / self.nv)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        n = np.stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], axis=-1).reshape(-1, 3)
        ring = np.stack([np.cos(uu), np.sin(uu), np.zeros_like(uu)], axis=-1).reshape(-1, 3)
        verts = self.c + self.R * ring + self.r * n
        iu, iv = np.meshgrid(np.arange(self.nu), np.arange(self.nv), indexing="ij")
        a = iu * self.nv + iv
        b = ((iu + 1) % self.nu) * self.nv + iv
        c = ((iu + 1) % self.nu) * self.nv + (iv + 1) % self.nv
        d = iu * self.nv + (iv + 1) % self.nv
        faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
        return verts, faces, n

    def describe(self):
        return {"type": "torus", "center": self.c.tolist(), "major": self.R, "minor": self.r,
                "tessellation": f"{self.nu} x {self.nv} (major x minor) grid, two triangles per cell, "
                                "vertices on the torus"}


class Cuboid:
    """Axis-aligned box with half extents `half` about `center`: its flat faces tessellate exactly."""

    def __init__(self, spec):
        self.c = np.asarray(spec.get("center", [0, 0, 0]), dtype=np.float64)
        self.h = np.asarray(spec["half"], dtype=np.float64)
        self.hessian_bound = 0.0
        self.curvature = 0.0

    def sdf(self, p):
        q = np.abs(p - self.c) - self.h
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        return outside + np.minimum(q.max(axis=-1), 0.0)

    def normal(self, p):
        d = p - self.c
        q = np.abs(d) - self.h
        out = np.maximum(q, 0.0) * np.sign(d)
        no = np.linalg.norm(out, axis=-1, keepdims=True)
        inside = np.eye(3)[np.argmax(q, axis=-1)] * np.sign(d)
        return np.where(no > 0, out / np.where(no > 0, no, 1.0), inside)

    def crease_distance(self, p):
        """Distance from a surface point to the nearest edge: the second-smallest slack h_i - |d_i|."""
        slack = np.sort(np.abs(self.h - np.abs(p - self.c)), axis=-1)
        return slack[..., 1]

    def mesh(self):
        m = trimesh.creation.box(extents=2 * self.h)
        return self.c + np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64), None

    def describe(self):
        return {"type": "box", "center": self.c.tolist(), "half": self.h.tolist(),
                "tessellation": "12 triangles (exact: the faces are flat)"}


KINDS = {"sphere": Sphere, "torus": Torus, "box": Cuboid}


class Placed:
    """A primitive under a similarity transform, in world coordinates."""

    def __init__(self, spec):
        self.prim = KINDS[spec["type"]](spec)
        self.xf = Transform(spec.get("transform"))
        self.spec = spec

    def sdf(self, p):
        return self.xf.scale * self.prim.sdf(self.xf.to_local(p))

    def normal(self, p):
        return self.xf.normal_to_world(self.prim.normal(self.xf.to_local(p)))

    def crease_distance(self, p):
        return self.xf.scale * self.prim.crease_distance(self.xf.to_local(p))

    @property
    def curvature(self):
        return self.prim.curvature / self.xf.scale

    @property
    def hessian_bound(self):
        return self.prim.hessian_bound / self.xf.scale

    def mesh(self):
        v, f, n = self.prim.mesh()
        return self.xf.to_world(v), f, None if n is None else self.xf.normal_to_world(n)

    def describe(self):
        d = self.prim.describe()
        if "transform" in self.spec:
            d["transform"] = self.spec["transform"]
        return d


class Scene:
    """A union of disjoint primitives: the SDF is the minimum, the first hit is the nearest primitive's."""

    def __init__(self, spec):
        self.prims = [Placed(s) for s in spec["primitives"]]

    def sdf(self, p):
        return np.min(np.stack([q.sdf(p) for q in self.prims]), axis=0)

    def nearest(self, p):
        return np.argmin(np.stack([q.sdf(p) for q in self.prims]), axis=0)

    def normal(self, p):
        k = self.nearest(p)
        all_n = np.stack([q.normal(p) for q in self.prims])
        return np.take_along_axis(all_n, k[None, :, None], axis=0)[0]

    def crease_distance(self, p):
        k = self.nearest(p)
        all_c = np.stack([q.crease_distance(p) for q in self.prims])
        return np.take_along_axis(all_c, k[None, :], axis=0)[0]

    @property
    def curvature(self):
        return max(q.curvature for q in self.prims)

    def meshes(self):
        return [q.mesh() for q in self.prims]


def check_winding(verts, faces, normals, prim):
    """Every face's winding normal must point outwards (Mitsuba's one-sided diffuse BSDF depends on it)."""
    tri = verts[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centroid = tri.mean(axis=1)
    outward = prim.normal(centroid)
    bad = int(np.sum(np.sum(fn * outward, axis=-1) <= 0))
    if bad:
        raise ValueError(f"{bad} faces of {prim.describe()['type']} are wound inwards")


def tessellation_error(prim, level=6, chunk=40000):
    """Bound on the distance between a primitive's mesh and its analytic surface, and the normal error.

    |sdf| is sampled on a barycentric grid of `level` steps per triangle. Vertices lie on the surface, so the
    maximum of |sdf| over a triangle is at an interior critical point; the nearest grid node is within
    h / sqrt(3) (h = largest sub-triangle edge) and |sdf| there is lower by at most H h^2 / 6 (H bounds the
    Hessian of sdf along the triangle's plane), which is added. The normal error is the largest angle between
    the interpolated vertex normal (what Mitsuba shades with) and the analytic gradient at the same point,
    sampled on the same grid (faces without vertex normals use the face normal).
    """
    verts, faces, normals = prim.mesh()
    check_winding(verts, faces, normals, prim)
    ab = np.array([(a, b) for a in range(level + 1) for b in range(level + 1 - a)], dtype=np.float64) / level
    bary = np.stack([ab[:, 0], ab[:, 1], 1 - ab[:, 0] - ab[:, 1]], axis=-1)  # (S, 3)
    # Face normals (flat faces) are compared at interior nodes only: on an edge the analytic normal is ambiguous.
    interior = bary[np.all(bary > 1e-9, axis=1)]
    max_sdf, max_angle, max_edge = 0.0, 0.0, 0.0
    for lo in range(0, len(faces), chunk):
        f = faces[lo:lo + chunk]
        tri = verts[f]  # (F, 3, 3)
        edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=-1)
        max_edge = max(max_edge, float(edges.max()))
        pts = np.matmul(bary, tri).reshape(-1, 3)
        max_sdf = max(max_sdf, float(np.abs(prim.sdf(pts)).max()))
        if normals is not None:
            ni = np.matmul(bary, normals[f]).reshape(-1, 3)
        else:
            fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            ni = np.repeat(fn, len(interior), axis=0)
            pts = np.matmul(interior, tri).reshape(-1, 3)
        ni /= np.linalg.norm(ni, axis=-1, keepdims=True)
        na = prim.normal(pts)
        cos = np.clip(np.sum(ni * na, axis=-1), -1.0, 1.0)
        max_angle = max(max_angle, float(np.arccos(cos).max()))
    h = max_edge / level
    bound = max_sdf + prim.hessian_bound * h * h / 6.0
    return {"triangles": int(len(faces)), "vertices": int(len(verts)), "max_edge": max_edge,
            "sampled_max_abs_sdf": max_sdf, "delta_mesh": bound, "max_normal_angle_rad": max_angle,
            "grid_level": level}
