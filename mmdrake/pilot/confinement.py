"""Whether a goal is confined (beyond the paper): obstacles within the repulsion's
range of the goal on several sides, as in a shelf's cubby.

There the repulsive fields (paper 4.2) of the walls round the goal balance the
goal's pull before the tip gets in, so the pilot (paper 6: the planner configures
the reactive layer) decides, once and before the run (the obstacles are static),
to hand the arm a final pose instead. A side is one of the six directions +-x,
+-y, +-z: the nearest point of an obstacle within `influence` of the goal counts on
the side of its offset's largest component.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

CONFINED_SIDES = 3  # (count): sides with an obstacle in range that make a goal confined


def nearest_point(shape, position, point) -> np.ndarray:
    """The point of an obstacle nearest `point` (the point itself inside it). A
    shape is told by its fields, as `navigator.footprint`: a box (axis-aligned) has
    `size`, an upright cylinder `radius` and `length`, a sphere `radius` only."""
    c, p = np.asarray(position, dtype=float), np.asarray(point, dtype=float)
    if hasattr(shape, "size"):
        half = np.asarray(shape.size, dtype=float) / 2
        return np.clip(p, c - half, c + half)
    d = p - c
    if hasattr(shape, "length"):
        r = math.hypot(d[0], d[1])
        k = 1.0 if r <= shape.radius else shape.radius / r
        z = min(max(d[2], -shape.length / 2), shape.length / 2)
        return c + np.array([k * d[0], k * d[1], z])
    r = float(np.linalg.norm(d))
    return p if r <= shape.radius else c + d * (shape.radius / r)


def sides_in_range(obstacles: Sequence, goal, influence: float) -> set[tuple[int, int]]:
    """The sides (axis, sign) on which an obstacle is within `influence` (m) of
    the goal (an obstacle holding the goal counts on no side)."""
    goal = np.asarray(goal, dtype=float)
    sides = set()
    for ob in obstacles:
        d = nearest_point(ob.shape, ob.position, goal) - goal
        r = float(np.linalg.norm(d))
        if 0.0 < r < influence:
            axis = int(np.argmax(np.abs(d)))
            sides.add((axis, 1 if d[axis] > 0 else -1))
    return sides


def is_confined(obstacles: Sequence, goal, influence: float,
                sides: int = CONFINED_SIDES) -> bool:
    """Whether obstacles are within `influence` (m) of the goal on at least `sides`
    of its six sides."""
    return len(sides_in_range(obstacles, goal, influence)) >= sides


def approach_directions(obstacles: Sequence, goal, influence: float,
                        base) -> list[tuple[float, float]]:
    """The ways back out of a confined goal's place for a base at `base` (x, y):
    the open horizontal sides (no obstacle in range), the one most along the goal
    to the base first, then the goal to the base itself."""
    goal = np.asarray(goal, dtype=float)
    out = np.asarray(base, dtype=float) - goal[:2]
    n = float(np.linalg.norm(out))
    out = out / n if n > 0 else np.array([1.0, 0.0])
    blocked = sides_in_range(obstacles, goal, influence)
    sides = [(axis, sign) for axis in (0, 1) for sign in (1, -1)
             if (axis, sign) not in blocked]
    sides.sort(key=lambda side: -side[1] * out[side[0]])
    ways = [(float(sign) if axis == 0 else 0.0, float(sign) if axis == 1 else 0.0)
            for axis, sign in sides]
    return ways + [(float(out[0]), float(out[1]))]
