"""The arm tucked through a gap (beyond the paper; paper 6: the planner
configures the reactive layer).

With fast damping the arm reaches out as the base nears the goal (paper figure
2's damping delays the reach, and the pilot uses it): through a door near the
goal, an arm reaching sideways meets the door's jambs and pins the base there.
Along the timed motion, planned before the start, the pilot finds where the base
passes between tall obstacles (walls: from the floor to above TUCK_TOP) nearer
each other than TUCK_GAP, one on each side of its way; from TUCK_AHEAD before such
a span to TUCK_AFTER past it the arm is pulled upright over the base (stage
TUCKED, the move-to-configuration schema), the waist turned to the goal's bearing
from the span's end, and the goal's pull off.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mmdrake.core.robot import BASE_HEIGHT
from mmdrake.pilot.navigator import footprint

TUCK_TOP = 1.5  # m: an obstacle from the floor to above this is a wall
TUCK_GAP = 1.5  # m: walls either side of the way, together nearer than this: a gap
TUCK_AHEAD = 0.6  # m: the arm tucks this far along the motion before the gap
TUCK_AFTER = 0.2  # m: ... and stays tucked this far past it


def walls(obstacles: Sequence) -> list[tuple]:
    """The footprints (`navigator.footprint`) of the obstacles from the floor to
    above TUCK_TOP."""
    out = []
    for ob in obstacles:
        fp = footprint(ob.shape, ob.position, BASE_HEIGHT)
        if fp is not None and _top(ob) > TUCK_TOP:
            out.append(fp)
    return out


def _top(ob) -> float:
    z, shape = ob.position[2], ob.shape
    if hasattr(shape, "size"):
        return z + shape.size[2] / 2
    if hasattr(shape, "length"):
        return z + shape.length / 2
    return z + shape.radius


def nearest_on_footprint(fp, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The footprint's points nearest the points (x, y) (arrays)."""
    kind, cx, cy, extent = fp
    if kind == "box":
        hx, hy = extent
        return np.clip(x, cx - hx, cx + hx), np.clip(y, cy - hy, cy + hy)
    dx, dy = x - cx, y - cy
    r = np.hypot(dx, dy)
    k = np.where(r <= extent, 1.0, extent / np.maximum(r, 1e-12))
    inside = r <= extent
    return np.where(inside, x, cx + dx * k), np.where(inside, y, cy + dy * k)


def in_gap(footprints, x, y, heading):
    """Whether walls on both sides of a base at (x, y) driving along `heading`
    are together nearer than TUCK_GAP (scalars, or arrays of as many bases)."""
    x, y, heading = (np.asarray(v, dtype=float) for v in (x, y, heading))
    ux, uy = np.cos(heading), np.sin(heading)
    left = np.full(x.shape, np.inf)
    right = np.full(x.shape, np.inf)
    for fp in footprints:
        px, py = nearest_on_footprint(fp, x, y)
        dx, dy = px - x, py - y
        d = np.hypot(dx, dy)
        on_left = ux * dy - uy * dx >= 0.0
        left = np.where(on_left, np.minimum(left, d), left)
        right = np.where(on_left, right, np.minimum(right, d))
    out = left + right < TUCK_GAP
    return bool(out) if out.ndim == 0 else out


def gap_spans(motion, footprints, goal, waist_limit: float) -> tuple:
    """The spans (arc from, arc to, waist angle) of a TimedMotion through gaps,
    widened by TUCK_AHEAD and TUCK_AFTER; the waist angle is the goal's bearing
    from the span's last state, within +-`waist_limit`."""
    if motion is None or not footprints or len(motion.states) < 2:
        return ()
    states, arc = motion.states, motion.arc
    steps = np.diff(states[:, :2], axis=0)
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    inside = in_gap(footprints, states[:-1, 0], states[:-1, 1], headings).tolist()
    spans, start = [], None
    for i, now in enumerate([*inside, False]):
        if now and start is None:
            start = i
        elif not now and start is not None:
            end = i - 1
            ex, ey = states[end, :2]
            waist = math.atan2(goal[1] - ey, goal[0] - ex)
            waist = min(max(waist, -waist_limit), waist_limit)
            spans.append((float(arc[start]) - TUCK_AHEAD, float(arc[end]) + TUCK_AFTER,
                          waist))
            start = None
    return tuple(spans)


def span_at(spans, arc: float):
    """The span holding arc length `arc`, or None."""
    for span in spans:
        if span[0] <= arc <= span[1]:
            return span
    return None
