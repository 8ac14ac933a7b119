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
UNDER_GOAL = 0.02  # m: a goal below the base's top is at least this beyond the base's edge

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


def _distance(fp: tuple, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The distance (m) of the points (X, Y) to the footprint `fp`."""
    kind, x, y, ext = fp
    if kind == "circle":
        return np.hypot(X - x, Y - y) - ext
    return np.hypot(np.maximum(np.abs(X - x) - ext[0], 0.0),
                    np.maximum(np.abs(Y - y) - ext[1], 0.0))


class BaseMap:
    """The base's clearance on a grid of `cell` (m) laid over the room [lo, hi]^2:
    for each cell centre, its distance to the nearest footprint less BASE_RADIUS
    (m). With `top` above the base's height, obstacles up to it count too (the arm,
    carried over the base, meets them). With `window` (x0, y0, x1, y1) in m, only
    the room's cells that window covers are kept: the same cells, with the same
    values, as on the whole room's grid, so planning on a window costs its area,
    not the room's. `axis` and `axis_y` are the kept cells' centres along x and y;
    `bounds` (x0, y0, x1, y1) is the edge of the kept cells. `deferred`: the
    clearance is computed by `fill`, a band of rows at a time. With `reach` (m),
    only the cells within it of a footprint are measured (each footprint's cost
    follows its own neighbourhood, not the room): the clearance reads
    min(true distance, reach) - BASE_RADIUS."""

    def __init__(self, obstacles: Sequence, lo: float, hi: float,
                 cell: float = 0.05, top: float = BASE_HEIGHT, window=None,
                 deferred: bool = False, reach: float | None = None):
        self.lo, self.cell = float(lo), float(cell)
        self.reach = reach
        n = int(round((hi - lo) / cell))
        if window is None:
            i0, j0, i1, j1 = 0, 0, n, n
        else:
            x0, y0, x1, y1 = window
            i0, j0 = (min(max(int(math.floor((v - lo) / cell)), 0), n) for v in (x0, y0))
            i1, j1 = (min(max(int(math.ceil((v - lo) / cell)), 0), n) for v in (x1, y1))
            i1, j1 = max(i1, i0 + 1), max(j1, j0 + 1)
        self.room_cells = n
        self.offset = (i0, j0)
        self.axis = self.lo + cell * (np.arange(i0, i1) + 0.5)
        self.axis_y = self.lo + cell * (np.arange(j0, j1) + 0.5)
        self.bounds = (self.lo + cell * i0, self.lo + cell * j0,
                       self.lo + cell * i1, self.lo + cell * j1)
        self.whole = (i0, j0, i1, j1) == (0, 0, n, n)
        self._last = (i1 - i0 - 1, j1 - j0 - 1)
        self._footprints = [fp for ob in obstacles
                            if (fp := footprint(ob.shape, ob.position, top)) is not None]
        self.clearance = np.empty((i1 - i0, j1 - j0))
        self._filled = 0  # rows of `clearance` computed
        self._grids = None
        if not deferred:
            self.fill()

    @property
    def ready(self) -> bool:
        return self._filled == len(self.axis)

    def fill(self, cells: int | None = None) -> bool:
        """Computes about `cells` more cells of the clearance, a band of rows (all
        that are left with None); returns whether it is all computed."""
        nj = len(self.axis_y)
        rows = len(self.axis) if cells is None else max(1, cells // nj)
        r0, r1 = self._filled, min(len(self.axis), self._filled + rows)
        if self.reach is None:
            distance = np.full((r1 - r0, nj), np.inf)
            for fp in self._footprints:
                np.minimum(distance, _distance(fp, self.axis[r0:r1, None],
                                               self.axis_y[None, :]), out=distance)
        else:
            distance = self._near(r0, r1)
        self.clearance[r0:r1] = distance - BASE_RADIUS
        self._filled = r1
        return self.ready

    def _near(self, r0: int, r1: int) -> np.ndarray:
        """Rows r0:r1's distance to the footprints, capped at `reach`: each
        footprint measured only on the cells its extent plus `reach` covers (those
        outside are farther than `reach` from it)."""
        reach, ax, ay = self.reach, self.axis, self.axis_y
        distance = np.full((r1 - r0, len(ay)), float(reach))
        if not self._footprints:
            return distance
        x, y, hx, hy = np.array([(x, y, *((e, e) if kind == "circle" else e))
                                 for kind, x, y, e in self._footprints]).T
        i0 = np.maximum(np.searchsorted(ax, x - hx - reach), r0).tolist()
        i1 = np.minimum(np.searchsorted(ax, x + hx + reach, "right"), r1).tolist()
        j0 = np.searchsorted(ay, y - hy - reach).tolist()
        j1 = np.searchsorted(ay, y + hy + reach, "right").tolist()
        for k, fp in enumerate(self._footprints):
            if i0[k] < i1[k] and j0[k] < j1[k]:
                block = distance[i0[k] - r0:i1[k] - r0, j0[k]:j1[k]]
                np.minimum(block, _distance(fp, ax[i0[k]:i1[k], None],
                                            ay[None, j0[k]:j1[k]]), out=block)
        return distance

    @property
    def X(self) -> np.ndarray:
        """The cell centres' x (m), one per cell."""
        return self._meshgrid()[0]

    @property
    def Y(self) -> np.ndarray:
        """The cell centres' y (m), one per cell."""
        return self._meshgrid()[1]

    def _meshgrid(self):
        if self._grids is None:
            self._grids = np.meshgrid(self.axis, self.axis_y, indexing="ij")
        return self._grids

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The cell holding (x, y), clamped to the grid."""
        i = int((x - self.lo) / self.cell) - self.offset[0]
        j = int((y - self.lo) / self.cell) - self.offset[1]
        ni, nj = self._last
        return (0 if i < 0 else ni if i > ni else i), (0 if j < 0 else nj if j > nj else j)

    def indices(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`index` of many points at once (the same cells)."""
        i = np.trunc((x - self.lo) / self.cell).astype(int) - self.offset[0]
        j = np.trunc((y - self.lo) / self.cell).astype(int) - self.offset[1]
        ni, nj = self._last
        return np.clip(i, 0, ni), np.clip(j, 0, nj)

    def point(self, i: int, j: int) -> np.ndarray:
        return np.array([self.axis[i], self.axis_y[j]])


def inner_reach(goal_height: float) -> float:
    """The nearest the base's axis comes to the goal in the plane (m): off the
    goal's own spot, by UNDER_GOAL beyond the base's edge, for goals below the
    base's top; 0 above it."""
    return BASE_RADIUS + UNDER_GOAL if goal_height < BASE_HEIGHT else 0.0


def goal_region(base_map: BaseMap, goal, slack: float = 0.0,
                waist_limit: float = math.pi) -> np.ndarray:
    """Free cells from which the arm reaches the goal: within its horizontal reach
    at the goal's height less `slack`, off the goal's own spot when it is below the
    base's top, and with the goal's bearing within +-`waist_limit` (the base never
    turns, so the waist alone points the arm: its range leaves a blind sector)."""
    goal = np.asarray(goal, dtype=float)
    reach = horizontal_reach(goal[2]) - slack
    region = np.zeros(base_map.clearance.shape, dtype=bool)
    # Only the cells of the box round the reach can be in it (one cell more each side).
    i0, j0 = base_map.index(goal[0] - reach, goal[1] - reach)
    i1, j1 = base_map.index(goal[0] + reach, goal[1] + reach)
    box = (slice(max(i0 - 1, 0), i1 + 2), slice(max(j0 - 1, 0), j1 + 2))
    dx = goal[0] - base_map.axis[box[0]][:, None]
    dy = goal[1] - base_map.axis_y[box[1]][None, :]
    to_goal = np.hypot(dx, dy)
    near = (base_map.clearance[box] > 0) & (to_goal <= reach)
    near &= np.abs(np.arctan2(dy, dx)) <= waist_limit
    if goal[2] < BASE_HEIGHT:
        near &= to_goal > inner_reach(goal[2])
    region[box] = near
    return region


def base_region(base_map: BaseMap, xy, radius: float) -> np.ndarray:
    """Free cells within `radius` (m) of the base position `xy` (a final pose's)."""
    dx = xy[0] - base_map.axis[:, None]
    dy = xy[1] - base_map.axis_y[None, :]
    return (base_map.clearance > 0) & (np.hypot(dx, dy) <= radius)


class CostToGo:
    """The cost-to-go to the `target` cells of a grid over its cells of finite
    `step_cost`: a step to one of the 8 neighbours costs its length (`cell` or its
    diagonal) times the step cost of the cell it leaves. The result is the
    shortest-route fixpoint that relaxing every step until nothing changes ends at
    (every such relaxation from infinity ends at the same floats), found frontier
    by frontier in order of cost (Dial's buckets, one cell's length wide), so the
    work follows the cells reached and can be spread: `advance(budget)` relaxes
    the frontiers of about `budget` cells and returns whether it is done."""

    def __init__(self, step_cost: np.ndarray, target: np.ndarray, cell: float):
        ni, nj = step_cost.shape
        width = nj + 2
        padded = np.full((ni + 2, width), np.inf)  # a blocked border: no bounds checks
        padded[1:-1, 1:-1] = step_cost
        self._step = padded.ravel()
        self._cost = np.full(padded.size, np.inf)
        self.cost = self._cost.reshape(padded.shape)[1:-1, 1:-1]
        self._width = width
        self._offsets = np.array([di * width + dj for di, dj in _STEPS])[:, None]
        self._lengths = np.array([cell * math.hypot(di, dj) for di, dj in _STEPS])[:, None]
        self._bucket = float(cell)
        self._nodes = np.flatnonzero(np.pad(target, 1))
        self._keys = np.zeros(self._nodes.size, dtype=np.int64)
        self._cost[self._nodes] = 0.0
        self._stamp = np.zeros(padded.size, dtype=np.int64)
        self.relaxed = 0  # cells whose steps were relaxed, in all

    @property
    def done(self) -> bool:
        return self._nodes.size == 0

    def frontier(self) -> float:
        """A lower bound on the cost of every cell not final yet (inf when done)."""
        return self._bucket * self._keys.min() if self._keys.size else math.inf

    def _distinct(self, cells: np.ndarray) -> np.ndarray:
        """`cells` without repeats (the last of each kept, in order)."""
        order = np.arange(cells.size)
        self._stamp[cells] = order
        return cells[self._stamp[cells] == order]

    def advance(self, budget: int | None = None, source=None) -> bool:
        """Relaxes frontiers, cheapest first, until done, about `budget` cells are
        relaxed, or the cost of the cell `source` (i, j) is final."""
        cost, keys = self._cost, self._keys
        flat = None if source is None else (source[0] + 1) * self._width + source[1] + 1
        while keys.size and (budget is None or budget > 0) and (
                flat is None or self._bucket * keys.min() <= cost[flat]):
            low = keys.min()
            first = keys == low
            nodes = self._distinct(self._nodes[first])
            self._nodes, keys = self._nodes[~first], keys[~first]
            if budget is not None and nodes.size > budget:  # the rest of the bucket later
                self._nodes = np.concatenate((self._nodes, nodes[budget:]))
                keys = np.concatenate((keys, np.full(nodes.size - budget, low)))
                nodes = nodes[:budget]
            to = nodes[None, :] + self._offsets
            reach = (cost[nodes][None, :] + self._lengths * self._step[to]).ravel()
            to = to.ravel()
            better = reach < cost[to]
            to = to[better]
            np.minimum.at(cost, to, reach[better])
            to = self._distinct(to)
            self._nodes = np.concatenate((self._nodes, to))
            keys = np.concatenate((keys, (cost[to] / self._bucket).astype(np.int64)))
            self.relaxed += nodes.size
            if budget is not None:
                budget -= nodes.size
        self._keys = keys
        return self.done


class Navigator:
    """Cost-to-go to the goal region over a BaseMap (see the module docstring).

    `only_from` (x, y): stop as soon as that point's cost is final (the rest of the
    grid may then be higher than its true cost-to-go). `deferred`: nothing is
    relaxed yet; `advance(budget)` does the work in parts (`CostToGo`) and `ready`
    tells when it is done (reading the costs before finishes the work at once).
    """

    def __init__(self, base_map: BaseMap, goal, *, comfort: float = 0.2,
                 penalty: float = 4.0, slack: float = 0.1,
                 waist_limit: float = math.pi, only_from=None, deferred: bool = False,
                 target: np.ndarray | None = None):
        """`target`, when given, is the region (cells) in place of the goal's."""
        self.map = base_map
        c = base_map.clearance
        step_cost = 1.0 + penalty * np.clip((comfort - c) / comfort, 0.0, 1.0)
        step_cost[~(c > 0)] = np.inf
        if target is None:
            target = goal_region(base_map, goal, slack, waist_limit)
        if not target.any():
            target = goal_region(base_map, goal)
        self._search = CostToGo(step_cost, target, base_map.cell)
        self._comfort = float(comfort)
        self._partial = only_from is not None
        if only_from is not None:
            self._search.advance(source=base_map.index(*only_from))
        elif not deferred:
            self._search.advance()

    @property
    def ready(self) -> bool:
        return self._search.done

    def advance(self, budget: int | None = None) -> bool:
        """Relaxes about `budget` more cells (all, with None); whether it is done."""
        return self._search.advance(budget)

    @property
    def cost(self) -> np.ndarray:
        """The cost-to-go of every cell (m, penalised; inf off the routes)."""
        if not self._partial:
            self._search.advance()
        return self._search.cost

    def cost_at(self, x: float, y: float) -> float:
        """The route length (penalised, m) from (x, y) to the goal region."""
        return float(self.cost[self.map.index(x, y)])

    def _visible(self, a: np.ndarray, b: np.ndarray, margin: float) -> bool:
        """Whether the base goes from a to b in a straight line with `margin` (m):
        every sample half a cell apart on the line, in the cell `BaseMap.index`
        gives, keeps more than `margin`."""
        n = max(2, int(np.linalg.norm(b - a) / (0.5 * self.map.cell)))
        s = np.linspace(0.0, 1.0, n)[:, None]
        p = a + s * (b - a)
        i, j = self.map.indices(p[:, 0], p[:, 1])
        return bool((self.map.clearance[i, j] > margin).all())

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
        ni, nj = cost.shape
        while travelled < lookahead and cost[i, j] > 0:
            options = [(cost[i + di, j + dj], i + di, j + dj) for di, dj in _STEPS
                       if 0 <= i + di < ni and 0 <= j + dj < nj]
            c, i2, j2 = min(options)
            if not c < cost[i, j]:
                break
            travelled += self.map.cell * math.hypot(i2 - i, j2 - j)
            i, j = i2, j2
            p = self.map.point(i, j)
            if self._visible(here, p, margin):
                best = p
        return best if best is not None else self.map.point(i, j)


def route_navigator(obstacles, room_size: float, goal, waist_limit: float,
                    reach: float | None = None) -> Navigator:
    """The pilot's navigator on a room of `room_size` (m): routes keeping
    ROUTE_CLEARANCE where they can, to base positions from which the waist, within
    +-`waist_limit`, points the arm at the goal; deferred (the pilot spreads its
    work over its checks, `Navigator.advance`). `reach`: the base map's."""
    return Navigator(BaseMap(obstacles, 0.0, room_size, reach=reach), goal,
                     comfort=ROUTE_CLEARANCE, waist_limit=waist_limit, deferred=True)
