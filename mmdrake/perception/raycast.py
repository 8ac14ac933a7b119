"""Rays against the scene's primitives: Sphere, Box and Cylinder, in closed form.

pydrake has no ray-cast query. The obstacles are Drake primitives whose exact
surfaces are known, so a ray meets each in closed form (a quadratic, or the slab
test), vectorised over the rays with numpy: exact where a mesh library
(trimesh, open3d) would first tessellate the shapes, and no dependency.
`cast` returns, for each ray, the distance to the first surface it meets and the
cosine of its incidence there (|ray . normal|), and which shape it met.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Box, Cylinder, Sphere


@dataclasses.dataclass(frozen=True)
class Primitive:
    """One shape in its own frame: `kind` sphere, box or cylinder (axis z);
    `size`: the radius, the half edges, or (radius, half length)."""

    kind: str
    size: tuple
    bound: float  # m; the radius of a sphere about the frame's origin holding it


def primitive(shape) -> Primitive | None:
    """The Primitive of a Drake shape, or None for a shape rays do not meet here."""
    if isinstance(shape, Sphere):
        r = shape.radius()
        return Primitive("sphere", (r,), r)
    if isinstance(shape, Box):
        h = (shape.width() / 2, shape.depth() / 2, shape.height() / 2)
        return Primitive("box", h, float(np.linalg.norm(h)))
    if isinstance(shape, Cylinder):
        r, h = shape.radius(), shape.length() / 2
        return Primitive("cylinder", (r, h), float(np.hypot(r, h)))
    return None


def _sphere(o, d, r):
    b = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - r * r
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    t = np.where((disc >= 0) & (t > 0), t, np.inf)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    return t, p / r


def _box(o, d, h):
    h = np.asarray(h)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-h - o) / d, (h - o) / d
    near, far = np.fmin(t1, t2), np.fmax(t1, t2)  # nan (0/0: in a slab's plane) dropped
    axis = np.argmax(near, axis=1)
    t_in, t_out = near.max(axis=1), far.min(axis=1)
    t = np.where((t_out >= t_in) & (t_in > 0), t_in, np.inf)
    n = np.zeros_like(o)
    rows = np.arange(len(o))
    n[rows, axis] = -np.sign(d[rows, axis])
    return t, n


def _cylinder(o, d, r, h):
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - r * r
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = (-b - np.sqrt(disc)) / a
        z = o[:, 2] + t_side * d[:, 2]
        t_side = np.where((disc >= 0) & (a > 0) & (t_side > 0) & (np.abs(z) <= h),
                          t_side, np.inf)
        cap = np.where(d[:, 2] < 0, h, -h)  # the cap the ray meets first
        t_cap = (cap - o[:, 2]) / d[:, 2]
        x, y = o[:, 0] + t_cap * d[:, 0], o[:, 1] + t_cap * d[:, 1]
        t_cap = np.where((t_cap > 0) & (x * x + y * y <= r * r), t_cap, np.inf)
    side = t_side <= t_cap
    t = np.where(side, t_side, t_cap)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    n = np.where(side[:, None], p * np.array([1.0, 1.0, 0.0]) / r,
                 np.stack([np.zeros_like(t), np.zeros_like(t), np.sign(cap)], axis=1))
    return t, n


def cast_one(prim: Primitive, R_WG: np.ndarray, p_WG: np.ndarray,
             origins: np.ndarray, directions: np.ndarray):
    """Distances (inf: no hit) and unit normals (world) of rays (N x 3, unit
    directions) against one primitive posed at (R_WG, p_WG)."""
    o = _rotated(origins - p_WG, R_WG)
    d = _rotated(directions, R_WG)
    if prim.kind == "sphere":
        t, n = _sphere(o, d, prim.size[0])
    elif prim.kind == "box":
        t, n = _box(o, d, prim.size)
    else:
        t, n = _cylinder(o, d, *prim.size)
    return t, _rotated(n, R_WG.T)


def _rotated(v: np.ndarray, R: np.ndarray) -> np.ndarray:
    """v @ R, row by row in the same operations whatever the rows' count (a
    matrix product's blocking makes a row's last bits depend on its neighbours),
    so a ray meets a shape the same cast alone or with others."""
    return v[:, :1] * R[0] + v[:, 1:2] * R[1] + v[:, 2:] * R[2]


def cast(shapes, origins: np.ndarray, directions: np.ndarray):
    """The first hit of each ray among `shapes` (a sequence of (Primitive, R_WG,
    p_WG)): distance (inf: none), |cos| of the incidence, index of the shape
    (-1: none)."""
    n_rays = len(origins)
    best = np.full(n_rays, np.inf)
    cosine = np.zeros(n_rays)
    which = np.full(n_rays, -1)
    for i, (prim, R_WG, p_WG) in enumerate(shapes):
        t, n = cast_one(prim, R_WG, p_WG, origins, directions)
        closer = t < best
        if closer.any():
            best[closer] = t[closer]
            cosine[closer] = np.abs(np.einsum("ij,ij->i", directions[closer], n[closer]))
            which[closer] = i
    return best, cosine, which
