"""The pilot's navigator on the sensed map (sensed mode, issue 21).

In sensed mode the pilot knows no obstacle before the start. Its navigator
(`pilot.navigator`) then plans on the obstacle map: each map point low enough
to touch the base (below the base's top) is a point in the plane, one per
FOOTPRINT_CELL (the sensed surface itself: the base's clearance is measured
from it). The route is planned again once the map has changed and
REPLAN_UPDATES of its updates have passed since the last plan began, so it
follows what the sensors have found. A plan's work is spread over the pilot's
checks (`refresh`, the navigator's budget of cells at each), the last plan in use
meanwhile, so no control step waits for a whole plan (but the circulation's read,
rare, which must see the latest map: `refresh()` without a budget); the base map
measures each point's clearance only as far as the routes read it (MEASURED), so
its cost follows the points, not the room.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mmdrake.core.robot import BASE_HEIGHT, BASE_RADIUS
from mmdrake.perception.voxel_map import VoxelMap
from mmdrake.pilot.navigator import ROUTE_CLEARANCE, Navigator, route_navigator

FOOTPRINT_CELL = 0.1  # m: the navigator keeps one map point per cell of this side
POINT_RADIUS = 1e-3  # m: each point's circle (a footprint needs a radius)
REPLAN_UPDATES = 10  # (count): the map's updates between two plans, at the least
# A cell farther than ROUTE_CLEARANCE from every point costs a route the same as
# one far away (`Navigator`'s step cost), so the base map measures no farther.
MEASURED = ROUTE_CLEARANCE + BASE_RADIUS + 0.05  # m: a point's clearance measured this far


class _Circle:
    """A footprint the navigator reads (`shape.radius`, `position`)."""

    __slots__ = ("shape", "position")

    def __init__(self, x: float, y: float, radius: float):
        self.shape = type("Round", (), {"radius": radius})()
        self.position = (x, y, 0.0)


def map_footprints(m: VoxelMap) -> list:
    """The map's points below the base's top, one per FOOTPRINT_CELL (the
    first point of each cell, as a circle of POINT_RADIUS)."""
    low = m.points[m.points[:, 2] <= BASE_HEIGHT]
    if not len(low):
        return []
    cells = np.floor(low[:, :2] / FOOTPRINT_CELL).astype(np.int64)
    cells -= cells.min(axis=0)
    _, first = np.unique(cells[:, 0] * (cells[:, 1].max() + 1) + cells[:, 1],
                         return_index=True)
    return [_Circle(float(x), float(y), POINT_RADIUS) for x, y in low[np.sort(first), :2]]


class MapNavigator:
    """A Navigator on the latest map (`latest()`: the map and its update count),
    planned again as it grows; the pilot reads it as its Navigator. Reads never
    start a plan: a plan is made by `advance` (the first) and `refresh` (the next
    ones), a budget at a time, and used once done (all at once without a budget:
    the one being made finished, or one begun on a stale map)."""

    def __init__(self, latest: Callable[[], tuple[VoxelMap, int]], room_size: float,
                 goal, waist_limit: float):
        self._latest = latest
        self._plan = lambda obstacles: route_navigator(obstacles, room_size, goal,
                                                       waist_limit, reach=MEASURED)
        self._map = None  # the map the last plan began on, and its update count
        self._update = -REPLAN_UPDATES
        self._navigator: Navigator | None = None  # the plan in use
        self._next: Navigator | None = None  # the plan being made
        self.plans = 0  # plans done

    @property
    def ready(self) -> bool:
        """Whether a plan is in use."""
        return self._navigator is not None

    def advance(self, budget: int | None = None) -> bool:
        """About `budget` cells (all, with None) of the first plan; whether done."""
        self.refresh(budget)
        return self.ready

    def refresh(self, budget: int | None = None):
        """About `budget` cells (all, with None) of the next plan's cost-to-go,
        begun on the latest map if none is being made and the map is stale; the
        plan is used once done."""
        if self._next is None:
            m, update = self._latest()
            if m is self._map or update - self._update < REPLAN_UPDATES:
                return
            self._next = self._plan(map_footprints(m))
            self._map, self._update = m, update
        if self._next.advance(budget):
            self._navigator, self._next = self._next, None
            self.plans += 1

    def _current(self) -> Navigator:
        if self._navigator is None:  # read before any budget: the first plan at once
            self.advance()
        return self._navigator

    @property
    def map(self):
        return self._current().map

    @property
    def cost(self) -> np.ndarray:
        return self._current().cost

    def cost_at(self, x: float, y: float) -> float:
        return self._current().cost_at(x, y)

    def waypoint(self, x: float, y: float, lookahead: float = 1.0):
        return self._current().waypoint(x, y, lookahead)
