"""The robot's and the room's shapes as outlines, projected orthographically.

Every illustration geometry of the model (the base, the wheels, the heading cube,
each link) and of the scene is placed by the plant's forward kinematics; its
projection is the convex hull of the shape's outline points.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Role, Sphere

_N_CIRCLE = 32


def circle(n: int = _N_CIRCLE) -> np.ndarray:
    """n points of the unit circle."""
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([np.cos(a), np.sin(a)])


def hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2D points (Andrew's monotone chain), counter-clockwise."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def shape_points(shape) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """Surface points (geometry frame) and spheres (centre, radius) of a shape.

    The shape's projection is the convex hull of the points' projections and of the
    spheres' projected discs: exact for boxes, cylinders, spheres and capsules.
    """
    if isinstance(shape, Box):
        s = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        return corners * s, []
    if isinstance(shape, Cylinder):
        c = circle() * shape.radius()
        h = shape.length() / 2
        return np.vstack([np.column_stack([c, np.full(len(c), z)]) for z in (-h, h)]), []
    if isinstance(shape, Sphere):
        return np.zeros((0, 3)), [(np.zeros(3), shape.radius())]
    if isinstance(shape, Capsule):
        h = shape.length() / 2
        return np.zeros((0, 3)), [(np.array([0, 0, z]), shape.radius()) for z in (-h, h)]
    if isinstance(shape, Ellipsoid):
        a, b, c = shape.a(), shape.b(), shape.c()
        u = circle(16)
        pts = [np.column_stack([a * u[:, 0] * np.cos(t), b * u[:, 1] * np.cos(t),
                                np.full(len(u), c * np.sin(t))])
               for t in np.linspace(-np.pi / 2, np.pi / 2, 9)]
        return np.vstack(pts), []
    # Meshes are not drawn (the model and the scenarios have none).
    return np.zeros((0, 3)), []


class Outline:
    """One illustration geometry, ready to be placed and projected."""

    def __init__(self, gid, body, X_BG, shape, rgba, name):
        self.gid, self.body, self.X_BG, self.name = gid, body, X_BG, name
        self.points, self.spheres = shape_points(shape)
        self.rgba = np.asarray(rgba, dtype=float)

    def world_points(self, X_WB) -> np.ndarray:
        """Points whose projection's convex hull is the outline, in the world."""
        X_WG = X_WB.multiply(self.X_BG)
        R, p = X_WG.rotation().matrix(), X_WG.translation()
        parts = [self.points @ R.T + p] if len(self.points) else []
        for centre, radius in self.spheres:
            c = R @ centre + p
            # Any projection of a sphere is its disc: circles in all three planes.
            u = circle() * radius
            for axes in ((0, 1), (0, 2), (1, 2)):
                ring = np.tile(c, (len(u), 1))
                ring[:, axes[0]] += u[:, 0]
                ring[:, axes[1]] += u[:, 1]
                parts.append(ring)
        return np.vstack(parts) if parts else np.zeros((0, 3))


def outlines(built) -> tuple[list[Outline], list[Outline]]:
    """(robot outlines, world outlines) from the plant's illustration geometry."""
    plant, inspector = built.plant, built.scene_graph.model_inspector()
    robot_bodies = set(plant.GetBodyIndices(built.robot.instance))
    robot, world = [], []
    for gid in inspector.GetAllGeometryIds(Role.kIllustration):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
        if body is None:
            continue
        props = inspector.GetIllustrationProperties(gid)
        rgba = (0.7, 0.7, 0.7, 1.0)
        if props is not None and props.HasProperty("phong", "diffuse"):
            c = props.GetProperty("phong", "diffuse")
            rgba = (c.r(), c.g(), c.b(), c.a())
        name = inspector.GetName(gid)
        outline = Outline(gid, body.index(), inspector.GetPoseInFrame(gid),
                           inspector.GetShape(gid), rgba, name)
        if body.index() in robot_bodies:
            robot.append(outline)
        elif not name.endswith("floor"):
            world.append(outline)
    return robot, world

