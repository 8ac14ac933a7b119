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


def _nearest(fp, x: float, y: float) -> tuple[float, float]:
    kind, cx, cy, extent = fp
    if kind == "box":
        hx, hy = extent
        return min(max(x, cx - hx), cx + hx), min(max(y, cy - hy), cy + hy)
    dx, dy = x - cx, y - cy
    r = math.hypot(dx, dy)
    if r <= extent:
        return x, y
    return cx + dx * extent / r, cy + dy * extent / r


def in_gap(footprints, x: float, y: float, heading: float) -> bool:
    """Whether walls on both sides of a base at (x, y) driving along `heading`
    are together nearer than TUCK_GAP."""
    ux, uy = math.cos(heading), math.sin(heading)
    left = right = math.inf
    for fp in footprints:
        px, py = _nearest(fp, x, y)
        dx, dy = px - x, py - y
        d = math.hypot(dx, dy)
        if ux * dy - uy * dx >= 0.0:
            left = min(left, d)
        else:
            right = min(right, d)
    return left + right < TUCK_GAP


def gap_spans(motion, footprints, goal, waist_limit: float) -> tuple:
    """The spans (arc from, arc to, waist angle) of a TimedMotion through gaps,
    widened by TUCK_AHEAD and TUCK_AFTER; the waist angle is the goal's bearing
    from the span's last state, within +-`waist_limit`."""
    if motion is None or not footprints or len(motion.states) < 2:
        return ()
    states, arc = motion.states, motion.arc
    steps = np.diff(states[:, :2], axis=0)
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    inside = [in_gap(footprints, float(x), float(y), float(h))
              for (x, y), h in zip(states[:-1, :2], headings, strict=True)]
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
