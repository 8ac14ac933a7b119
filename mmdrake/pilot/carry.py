"""The arm carried tucked under hanging obstacles (beyond the paper; paper 6: the
planner configures the reactive layer).

The timed motion (`motion_plan`) keeps the base's footprint clear of everything
reaching below TIMED_HEIGHT: the arm, carried as the schemas move it, may lean
out over the base's edge. In clutter, obstacles hanging above the base's top
then close every way to the goal though the base itself passes under them. When
they do (no way at the motion's margin on that map, `blocked`), the pilot plans
on a `CarryMap` instead: obstacles reaching below the base's top keep the base's
footprint clear, those hanging above it (up to CARRY_TOP, the upright arm's
height) only the tucked arm's column, CARRY_RADIUS round the base's axis (the
motion keeps the timed motion's margin on it, or CARRY_MARGIN where that finds no
way). Where the motion then passes within OVERHEAD_NEAR of such an obstacle
(`overhead_spans`), the arm is tucked upright over the base (stage TUCKED, as
through a gap between walls, `tuck`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mmdrake.core.robot import BASE_HEIGHT, BASE_RADIUS
from mmdrake.pilot.navigator import BaseMap, CostToGo, footprint, goal_region
from mmdrake.pilot.tuck import TUCK_AFTER, TUCK_AHEAD, gap_spans, nearest_on_footprint

CARRY_TOP = 1.6  # m: obstacles reaching below this meet the arm tucked upright
CARRY_RADIUS = 0.12  # m: the tucked arm's column round the base's axis (its turret's 0.09)
CARRY_MARGIN = 0.03  # m: the carried motion's clearance (as the final pose's)
OVERHEAD_NEAR = 0.7  # m: the base's axis this near a hanging obstacle: the arm tucked


def hanging(obstacles: Sequence) -> list:
    """The obstacles above the base's top reaching below CARRY_TOP."""
    return [ob for ob in obstacles
            if footprint(ob.shape, ob.position, BASE_HEIGHT) is None
            and footprint(ob.shape, ob.position, CARRY_TOP) is not None]


class CarryMap(BaseMap):
    """A BaseMap (same grid, `top` ignored) whose clearance is the base's
    footprint's from the obstacles reaching below the base's top, and the tucked
    arm's (CARRY_RADIUS) from those hanging above it (`hanging`)."""

    def __init__(self, obstacles: Sequence, lo: float, hi: float, cell: float = 0.05,
                 top: float = BASE_HEIGHT, window=None, deferred: bool = False):
        self._over = BaseMap(hanging(obstacles), lo, hi, cell, top=CARRY_TOP,
                             window=window, deferred=True)
        super().__init__(obstacles, lo, hi, cell, top=BASE_HEIGHT, window=window,
                         deferred=deferred)

    def fill(self, cells: int | None = None) -> bool:
        if not self._over.ready:
            self._over.fill()
        r0 = self._filled
        done = super().fill(cells)
        rows = slice(r0, self._filled)
        np.minimum(self.clearance[rows],
                   self._over.clearance[rows] + (BASE_RADIUS - CARRY_RADIUS),
                   out=self.clearance[rows])
        return done


def blocked(base_map: BaseMap, goal, start, margin: float, slack: float,
            waist_limit: float) -> bool:
    """Whether no way keeping more than `margin` (m) of clearance on `base_map`
    (filled) joins the base at `start` (x, y) to the goal's reach
    (`navigator.goal_region`): then no timed motion keeping that margin gets
    there either (`joined`)."""
    region = goal_region(base_map, goal, slack, waist_limit)
    return not joined(base_map, region, start, margin)


def joined(base_map: BaseMap, region: np.ndarray, start, margin: float) -> bool:
    """Whether a way over the 8-connected cells keeping more than `margin` (m) of
    clearance on `base_map` joins the base at `start` (x, y) to a cell of
    `region` (`navigator.CostToGo`)."""
    free = base_map.clearance > margin
    region = region & free
    i, j = base_map.index(*start[:2])
    if region[i, j] or not region.any():
        return bool(region[i, j])
    step = np.where(free, 1.0, np.inf)
    step[i, j] = 1.0  # the base may start nearer than the margin
    search = CostToGo(step, region, base_map.cell)
    search.advance(source=(i, j))
    return bool(np.isfinite(search.cost[i, j]))


def joined_places(base_map: BaseMap, goal, start, margin: float) -> np.ndarray:
    """The (x, y) centres of the cells of the goal's reach (`navigator.goal_region`,
    no slack, the waist's whole range) that a way keeping more than `margin` (m)
    of clearance on `base_map` joins to the base at `start` (as `joined`)."""
    free = base_map.clearance > margin
    i, j = base_map.index(*start[:2])
    step = np.where(free, 1.0, np.inf)
    step[i, j] = 1.0  # the base may start nearer than the margin
    target = np.zeros(free.shape, dtype=bool)
    target[i, j] = True
    search = CostToGo(step, target, base_map.cell)
    search.advance()
    cells = goal_region(base_map, goal) & free & np.isfinite(search.cost)
    ci, cj = np.nonzero(cells)
    return np.column_stack((base_map.axis[ci], base_map.axis_y[cj]))


def overhead_spans(motion, obstacles: Sequence, goal, waist_limit: float) -> tuple:
    """The spans (arc from, arc to, waist angle, what) of a TimedMotion whose base passes
    within OVERHEAD_NEAR of a hanging obstacle's footprint, widened by TUCK_AHEAD
    and TUCK_AFTER as `tuck.gap_spans`'s; the waist angle is the goal's bearing
    from the span's last state, within +-`waist_limit`."""
    over = [fp for ob in hanging(obstacles)
            if (fp := footprint(ob.shape, ob.position, CARRY_TOP)) is not None]
    if motion is None or not over or len(motion.states) < 2:
        return ()
    x, y = motion.states[:, 0], motion.states[:, 1]
    near = np.zeros(len(x), dtype=bool)
    for fp in over:
        px, py = nearest_on_footprint(fp, x, y)
        near |= np.hypot(px - x, py - y) < OVERHEAD_NEAR
    arc, spans, start = motion.arc, [], None
    for i, now in enumerate([*near.tolist(), False]):
        if now and start is None:
            start = i
        elif not now and start is not None:
            end = i - 1
            waist = float(np.arctan2(goal[1] - y[end], goal[0] - x[end]))
            waist = min(max(waist, -waist_limit), waist_limit)
            spans.append((float(arc[start]) - TUCK_AHEAD, float(arc[end]) + TUCK_AFTER,
                          waist, "obstacles hanging above the base's way"))
            start = None
    return tuple(spans)


def tuck_spans(wall_footprints, obstacles: Sequence, goal, waist_limit: float):
    """The function of a TimedMotion giving its spans with the arm tucked: through
    gaps between walls (`tuck.gap_spans`) and, on a motion planned on a CarryMap,
    by hanging obstacles (`overhead_spans`), in the order of the motion."""
    def spans(motion) -> tuple:
        out = gap_spans(motion, wall_footprints, goal, waist_limit)
        if motion is not None and motion.carried:
            out = tuple(sorted(out + overhead_spans(motion, obstacles, goal, waist_limit)))
        return out
    return spans
