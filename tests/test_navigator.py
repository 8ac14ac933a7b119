"""The navigator (issue 7, the pilot's planner): footprints, cost-to-go, waypoints."""

import math

import numpy as np
import pytest

from mmdrake.core.robot import BASE_HEIGHT, BASE_RADIUS, horizontal_reach
from mmdrake.pilot.navigator import BaseMap, Navigator, footprint, goal_region
from mmdrake.sim import config as sc


def box(x, y, sx, sy, height=1.0):
    return sc.Obstacle(name=f"box_{x}_{y}", shape=sc.Box(size=[sx, sy, height]),
                       position=[x, y, height / 2])


GOAL = [4.0, 2.5, 0.7]


def follow(nav, start, step=0.05, max_steps=400):
    """Steps the base toward successive waypoints; returns the visited points."""
    p = np.array(start, dtype=float)
    path = [p.copy()]
    for _ in range(max_steps):
        if nav.cost_at(*p) == 0.0:
            break
        w = nav.waypoint(*p)
        assert w is not None
        d = w - p
        p = p + d / max(np.linalg.norm(d), 1e-9) * min(step, np.linalg.norm(d))
        path.append(p.copy())
    return np.array(path)


def test_footprints_are_what_reaches_the_base():
    high = footprint(sc.Sphere(radius=0.2), [1.0, 1.0, BASE_HEIGHT + 0.25])
    grazing = footprint(sc.Sphere(radius=0.2), [1.0, 1.0, BASE_HEIGHT + 0.1])
    hanging = footprint(sc.Cylinder(radius=0.1, length=0.2), [1.0, 1.0, 1.0])
    crate = footprint(sc.Box(size=[0.4, 0.6, 1.0]), [2.0, 3.0, 0.5])
    assert high is None and hanging is None
    assert grazing[0] == "circle"
    assert grazing[3] == pytest.approx(math.sqrt(0.2 ** 2 - 0.1 ** 2))
    assert crate == ("box", 2.0, 3.0, (0.2, 0.3))


def test_open_floor_cost_is_the_straight_distance_to_the_reach():
    nav = Navigator(BaseMap([], 0.0, 5.0), GOAL, slack=0.1)
    start = (1.0, 2.5)
    expected = (GOAL[0] - start[0]) - (horizontal_reach(GOAL[2]) - 0.1)
    assert nav.cost_at(*start) == pytest.approx(expected, abs=0.06)
    w = nav.waypoint(*start, lookahead=1.0)
    assert w[1] == pytest.approx(2.5, abs=0.1)  # straight at the goal
    assert w[0] - start[0] == pytest.approx(1.0, abs=0.08)


def test_the_route_goes_round_a_wall_and_keeps_the_base_clear():
    wall = [box(2.5, 2.0, 0.2, 3.0)]  # from y = 0.5 to 3.5, across the path
    base_map = BaseMap(wall, 0.0, 5.0)
    nav = Navigator(base_map, GOAL)
    start = (1.0, 2.5)
    assert nav.cost_at(*start) > 1.5 * ((GOAL[0] - start[0]) - horizontal_reach(GOAL[2]))
    path = follow(nav, start)
    assert nav.cost_at(*path[-1]) == 0.0
    clearance = [base_map.clearance[base_map.index(*p)] for p in path]
    assert min(clearance) > 0.1
    assert path[:, 1].max() > 3.5 + BASE_RADIUS  # round the wall's open end


def test_no_route_out_of_a_closed_ring():
    ring = [box(2.5, 2.5 + d, 2.0, 0.2) for d in (-1.0, 1.0)]
    ring += [box(2.5 + d, 2.5, 0.2, 2.0) for d in (-1.0, 1.0)]
    nav = Navigator(BaseMap(ring, 0.0, 5.0), [4.5, 2.5, 0.7])
    assert not np.isfinite(nav.cost_at(2.5, 2.5))
    assert nav.waypoint(2.5, 2.5) is None


def test_the_goal_region_leaves_out_the_waists_blind_sector():
    base_map = BaseMap([], 0.0, 5.0)
    everywhere = goal_region(base_map, GOAL)
    sighted = goal_region(base_map, GOAL, waist_limit=2.7)
    east = base_map.index(GOAL[0] + 0.4, GOAL[1])  # the goal due west: bearing pi
    west = base_map.index(GOAL[0] - 0.4, GOAL[1])
    assert everywhere[east] and not sighted[east]
    assert everywhere[west] and sighted[west]


def test_the_cost_to_go_is_dijkstras_on_the_same_grid():
    """The wavefront relaxes in place until nothing changes; its costs are the
    shortest penalised routes, the same floats as a textbook Dijkstra's on the
    same 8-connected grid and step costs."""
    import heapq

    base_map = BaseMap([box(2.5, 2.5, 0.2, 2.4), box(1.2, 1.0, 0.6, 0.6)], 0.0, 5.0)
    nav = Navigator(base_map, GOAL)
    c = base_map.clearance
    step_cost = 1.0 + 4.0 * np.clip((0.2 - c) / 0.2, 0.0, 1.0)
    h, n = base_map.cell, c.shape[0]
    cost = np.where(goal_region(base_map, GOAL, 0.1), 0.0, np.inf)
    heap = [(0.0, i, j) for i, j in zip(*np.nonzero(cost == 0.0), strict=True)]
    while heap:
        d, i, j = heapq.heappop(heap)
        if d > cost[i, j]:
            continue
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1),
                       (-1, -1)):
            a, b = i + di, j + dj
            if 0 <= a < n and 0 <= b < n and c[a, b] > 0:
                # A step into (a, b) from (i, j) costs its length times (a, b)'s
                # penalty: the cost-to-go of (a, b) goes through (i, j).
                new = d + h * math.hypot(di, dj) * step_cost[a, b]
                if new < cost[a, b]:
                    cost[a, b] = new
                    heapq.heappush(heap, (new, a, b))
    assert np.isfinite(nav.cost).sum() > 0.5 * n * n
    np.testing.assert_array_equal(nav.cost, cost)
