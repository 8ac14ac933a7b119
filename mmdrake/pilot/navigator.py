"""The navigator: a route for the base through the known obstacles (paper section 6).

The paper's future work puts a planner above the reactive layer, acting as a pilot
(in AuRA, Arkin 1990 [3], the navigator plans the legs the pilot hands to the motor
schemas). Here the planner works on the scenario's obstacle map, which the diagram
already holds:

- `footprint` and `BaseMap`: the obstacles that can touch the base (everything
  standing on the floor, and what hangs below the base's top), as circles and
  rectangles in the plane, and on a grid the clearance of the base's footprint
  (its centre's distance to them less the base radius).
- `Navigator`: the cost-to-go from every free cell to the goal region (base positions
  within the arm's reach of the goal), by wavefront relaxation on the grid, each step
  costing its length times a penalty that grows as the clearance falls below
  `comfort`, so routes keep to the middle of passages; and `waypoint`, the farthest
  point down the cost-to-go within `lookahead` that the base sees in a straight line.

The pilot asks for a route only once the reactive layer has stalled
(`route_navigator` builds its navigator); the schemas keep acting while it is
followed (the avoid-static-obstacle fields, the damper).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mmdrake.core.robot import BASE_HEIGHT, BASE_RADIUS, horizontal_reach

ROUTE_CLEARANCE = 0.35  # m: the pilot's routes keep this clearance where they can

_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


def footprint(shape, position, top: float = BASE_HEIGHT) -> tuple | None:
    """("circle", x, y, r) or ("box", x, y, (hx, hy)): what an obstacle occupies in
    the plane at heights 0 to `top` (the base's, by default), or None if it is
    above. A shape is told by its fields: a box has `size`, an upright cylinder
    `radius` and `length`, a sphere `radius` only."""
    x, y, z = position
    if hasattr(shape, "size"):
        if z - shape.size[2] / 2 < top:
            return ("box", x, y, (shape.size[0] / 2, shape.size[1] / 2))
    elif hasattr(shape, "length"):
        if z - shape.length / 2 < top:
            return ("circle", x, y, shape.radius)
    else:
        above = max(z - top, 0.0)
        if above < shape.radius:
            return ("circle", x, y, math.sqrt(shape.radius ** 2 - above ** 2))
    return None


class BaseMap:
    """The base's clearance on a grid of `cell` (m) over [lo, hi]^2: for each cell
    centre, its distance to the nearest footprint less BASE_RADIUS (m). With `top`
    above the base's height, obstacles up to it count too (the arm, carried over
    the base, meets them)."""

    def __init__(self, obstacles: Sequence, lo: float, hi: float,
                 cell: float = 0.05, top: float = BASE_HEIGHT):
        self.lo, self.cell = float(lo), float(cell)
        n = int(round((hi - lo) / cell))
        self.axis = self.lo + cell * (np.arange(n) + 0.5)
        X, Y = np.meshgrid(self.axis, self.axis, indexing="ij")
        self.X, self.Y = X, Y
        distance = np.full(X.shape, np.inf)
        for ob in obstacles:
            fp = footprint(ob.shape, ob.position, top)
            if fp is None:
                continue
            kind, x, y, ext = fp
            if kind == "circle":
                d = np.hypot(X - x, Y - y) - ext
            else:
                d = np.hypot(np.maximum(np.abs(X - x) - ext[0], 0.0),
                             np.maximum(np.abs(Y - y) - ext[1], 0.0))
            distance = np.minimum(distance, d)
        self.clearance = distance - BASE_RADIUS

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The cell holding (x, y), clamped to the grid."""
        n = len(self.axis) - 1
        i = int((x - self.lo) / self.cell)
        j = int((y - self.lo) / self.cell)
        return min(max(i, 0), n), min(max(j, 0), n)

    def point(self, i: int, j: int) -> np.ndarray:
        return np.array([self.axis[i], self.axis[j]])


def goal_region(base_map: BaseMap, goal, slack: float = 0.0,
                waist_limit: float = math.pi) -> np.ndarray:
    """Free cells from which the arm reaches the goal: within its horizontal reach
    at the goal's height less `slack`, off the goal's own spot when it is below the
    base's top, and with the goal's bearing within +-`waist_limit` (the base never
    turns, so the waist alone points the arm: its range leaves a blind sector)."""
    goal = np.asarray(goal, dtype=float)
    dx, dy = goal[0] - base_map.X, goal[1] - base_map.Y
    to_goal = np.hypot(dx, dy)
    near = (base_map.clearance > 0) & (to_goal <= horizontal_reach(goal[2]) - slack)
    near &= np.abs(np.arctan2(dy, dx)) <= waist_limit
    if goal[2] < BASE_HEIGHT:
        near &= to_goal > BASE_RADIUS + 0.02
    return near


class Navigator:
    """Cost-to-go to the goal region over a BaseMap (see the module docstring).

    `only_from` (x, y): stop as soon as that point's cost is final (the rest of the
    grid may then be higher than its true cost-to-go).
    """

    def __init__(self, base_map: BaseMap, goal, *, comfort: float = 0.2,
                 penalty: float = 4.0, slack: float = 0.1,
                 waist_limit: float = math.pi, only_from=None):
        self.map = base_map
        c = base_map.clearance
        free = c > 0
        step_cost = 1.0 + penalty * np.clip((comfort - c) / comfort, 0.0, 1.0)
        step_cost[~free] = np.inf
        target = goal_region(base_map, goal, slack, waist_limit)
        if not target.any():
            target = goal_region(base_map, goal)
        cost = np.where(target, 0.0, np.inf)
        h = base_map.cell
        source = None if only_from is None else base_map.index(*only_from)
        steps = []  # per step: the cells it goes from and to, and its cost there
        for di, dj in _STEPS:
            src = (slice(max(-di, 0), cost.shape[0] - max(di, 0)),
                   slice(max(-dj, 0), cost.shape[1] - max(dj, 0)))
            dst = (slice(max(di, 0), cost.shape[0] - max(-di, 0)),
                   slice(max(dj, 0), cost.shape[1] - max(-dj, 0)))
            steps.append((src, dst, (h * math.hypot(di, dj) * step_cost)[dst]))
        sweeps = 0
        while True:
            # Every step costs at least h, so after n sweeps every route of cost
            # below n h is found: `only_from`'s cost is then final.
            sweeps += 1
            if source is not None and sweeps * h > cost[source]:
                break
            last = cost.copy()
            for src, dst, length in steps:  # in place: a sweep carries costs further
                np.minimum(cost[dst], cost[src] + length, out=cost[dst])
            if np.array_equal(last, cost):
                break
        self.cost = cost
        self._comfort = float(comfort)

    def cost_at(self, x: float, y: float) -> float:
        """The route length (penalised, m) from (x, y) to the goal region."""
        return float(self.cost[self.map.index(x, y)])

    def _visible(self, a: np.ndarray, b: np.ndarray, margin: float) -> bool:
        """Whether the base goes from a to b in a straight line with `margin` (m)."""
        n = max(2, int(np.linalg.norm(b - a) / (0.5 * self.map.cell)))
        clearance = self.map.clearance
        for s in np.linspace(0.0, 1.0, n):
            p = a + s * (b - a)
            if not clearance[self.map.index(p[0], p[1])] > margin:
                return False
        return True

    def waypoint(self, x: float, y: float, lookahead: float = 1.0) -> np.ndarray | None:
        """The farthest point down the cost-to-go, within `lookahead` (m) of the
        path, that the base reaches in a straight line keeping half the comfort
        clearance (or what it has, if less); None off the map's routes."""
        i, j = self.map.index(x, y)
        cost = self.cost
        if not np.isfinite(cost[i, j]):
            return None
        here = np.array([x, y])
        margin = min(0.5 * self._comfort, self.map.clearance[i, j] - 1e-6)
        best = None
        travelled = 0.0
        n = cost.shape[0]
        while travelled < lookahead and cost[i, j] > 0:
            options = [(cost[i + di, j + dj], i + di, j + dj) for di, dj in _STEPS
                       if 0 <= i + di < n and 0 <= j + dj < n]
            c, i2, j2 = min(options)
            if not c < cost[i, j]:
                break
            travelled += self.map.cell * math.hypot(i2 - i, j2 - j)
            i, j = i2, j2
            p = self.map.point(i, j)
            if self._visible(here, p, margin):
                best = p
        return best if best is not None else self.map.point(i, j)


def route_navigator(obstacles, room_size: float, goal, waist_limit: float) -> Navigator:
    """The pilot's navigator on a room of `room_size` (m): routes keeping
    ROUTE_CLEARANCE where they can, to base positions from which the waist, within
    +-`waist_limit`, points the arm at the goal."""
    return Navigator(BaseMap(obstacles, 0.0, room_size), goal, comfort=ROUTE_CLEARANCE,
                     waist_limit=waist_limit)
