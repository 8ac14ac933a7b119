"""Signed distances from many points to one of the robot's shapes, vectorised.

The robot's collision shapes are spheres, capsules and cylinders (the model's
`limb_*` and `joint_*`). For the obstacle map's hundred-odd points near the robot
at every control step, SceneGraph's `ComputeSignedDistanceToPoint` costs a call
per point; these closed forms give the same distance, witness point and
gradient for all the points at once (a test compares them with SceneGraph's).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Capsule, Cylinder, Sphere


def shape_params(shape) -> tuple[str, tuple]:
    """(kind, dimensions) of a robot shape."""
    if isinstance(shape, Sphere):
        return "sphere", (shape.radius(),)
    if isinstance(shape, Capsule):
        return "capsule", (shape.radius(), shape.length() / 2)
    if isinstance(shape, Cylinder):
        return "cylinder", (shape.radius(), shape.length() / 2)
    raise ValueError(f"no point distance for a robot shape {type(shape).__name__}")


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    u = v / np.where(n > 1e-12, n, np.inf)[:, None]
    return n, u


def _round(p, r, h):
    """Sphere (h = 0) or capsule along z: distance, witness, gradient."""
    axis = np.zeros_like(p)
    axis[:, 2] = np.clip(p[:, 2], -h, h)
    n, u = _unit(p - axis)
    return n - r, axis + r * u, u


def _cylinder(p, r, h):
    """Outside, the nearest point of the solid; inside (rare: a sensed point in
    the robot), the nearer of the side and the cap."""
    rho = np.hypot(p[:, 0], p[:, 1])
    scale = np.minimum(rho, r) / np.where(rho > 1e-12, rho, np.inf)
    near = np.stack([p[:, 0] * scale, p[:, 1] * scale, np.clip(p[:, 2], -h, h)], axis=1)
    n, u = _unit(p - near)
    inside = n <= 1e-12
    if not inside.any():
        return n, near, u
    dr, dz = rho - r, np.abs(p[:, 2]) - h
    radial = np.stack([p[:, 0], p[:, 1], np.zeros(len(p))], axis=1) / np.where(
        rho > 1e-12, rho, np.inf)[:, None]
    side = dr >= dz
    up = np.outer(np.where(p[:, 2] >= 0, 1.0, -1.0), [0.0, 0.0, 1.0])
    grad = np.where(inside[:, None], np.where(side[:, None], radial, up), u)
    d = np.where(inside, np.maximum(dr, dz), n)
    witness = np.where(inside[:, None], p - d[:, None] * grad, near)
    return d, witness, grad


def signed_distances(kind: str, dims: tuple, p_G: np.ndarray):
    """Per point (N x 3, in the shape's frame): signed distance, the nearest point
    on the surface (frame G) and the distance's gradient (frame G, unit)."""
    if kind == "sphere":
        return _round(p_G, dims[0], 0.0)
    if kind == "capsule":
        return _round(p_G, *dims)
    return _cylinder(p_G, *dims)
