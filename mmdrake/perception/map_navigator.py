"""The pilot's navigator on the sensed map (sensed mode, issue 21).

In sensed mode the pilot knows no obstacle before the start. Its navigator
(`pilot.navigator`) then plans on the obstacle map: each map point low enough
to touch the base (below the base's top) is a point in the plane, one per
FOOTPRINT_CELL (the sensed surface itself: the base's clearance is measured
from it). The route is planned again once the map has
changed and REPLAN_UPDATES of its updates have passed since the last plan,
so it follows what the sensors have found, within a bounded cost.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mmdrake.core.robot import BASE_HEIGHT
from mmdrake.perception.voxel_map import VoxelMap
from mmdrake.pilot.navigator import Navigator, route_navigator

FOOTPRINT_CELL = 0.1  # m: the navigator keeps one map point per cell of this side
POINT_RADIUS = 1e-3  # m: each point's circle (a footprint needs a radius)
REPLAN_UPDATES = 10  # (count): the map's updates between two plans, at the least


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
    _, first = np.unique(np.floor(low[:, :2] / FOOTPRINT_CELL), axis=0,
                         return_index=True)
    return [_Circle(float(x), float(y), POINT_RADIUS) for x, y in low[np.sort(first), :2]]


class MapNavigator:
    """A Navigator on the latest map (`latest()`: the map and its update count),
    planned again as it grows; the pilot reads it as its Navigator."""

    def __init__(self, latest: Callable[[], tuple[VoxelMap, int]], room_size: float,
                 goal, waist_limit: float):
        self._latest = latest
        self._plan = lambda obstacles: route_navigator(obstacles, room_size, goal,
                                                       waist_limit)
        self._map = None
        self._update = -REPLAN_UPDATES
        self._navigator: Navigator | None = None
        self.plans = 0

    ready = True

    def advance(self, budget: int | None = None) -> bool:
        return True

    def _current(self) -> Navigator:
        m, update = self._latest()
        stale = m is not self._map and update - self._update >= REPLAN_UPDATES
        if self._navigator is None or stale:
            self._navigator = self._plan(map_footprints(m))
            self._navigator.advance()
            self._map, self._update = m, update
            self.plans += 1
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
