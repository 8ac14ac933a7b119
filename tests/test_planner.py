"""The pilot's planner at any room size (issue 19): a window of the room holds the
same cells as the whole room's grid, the cost-to-go is the relaxation's fixpoint
however its work is split, a search spread over budgets makes the same motion as
one run at once, and a scene shifted into a larger room, or scaled, is planned as
the same scene (no timing here: `mmdrake bench` times the planner)."""

import copy

import numpy as np
import pytest

from mmdrake.core.robot import horizontal_reach
from mmdrake.pilot import motion_plan
from mmdrake.pilot.motion_plan import (
    TIMED_HEIGHT,
    TIMED_MARGIN,
    ReachPlan,
    plan_to_reach,
    timed_slack,
)
from mmdrake.pilot.navigator import BaseMap, Navigator, route_navigator
from mmdrake.tools import scenes
from mmdrake.tools.bench.planner import scaled_scene

WAIST = 2.7


def _shifted(data, dx, dy):
    out = copy.deepcopy(data)
    out["start"]["base_x"] += dx
    out["start"]["base_y"] += dy
    out["goal"] = [data["goal"][0] + dx, data["goal"][1] + dy, data["goal"][2]]
    for ob in out["obstacles"]:
        x, y, z = ob["position"]
        ob["position"] = [x + dx, y + dy, z]
    return out


def _plan(data, room, budget=None) -> ReachPlan:
    s = data["start"]
    plan = plan_to_reach(scenes._obstacles(data), room, data["goal"],
                         (s["base_x"], s["base_y"], s["steer"]), WAIST)
    if budget is None:
        plan.advance()
    else:
        steps = 0
        while not plan.advance(budget):
            steps += 1
        assert steps > 0  # it was spread
    return plan


def test_a_window_holds_the_rooms_cells_with_the_same_values():
    data = scenes.scene_data(2, 5, "floor")
    obstacles = scenes._obstacles(data)
    room = BaseMap(obstacles, 0.0, 8.0, top=TIMED_HEIGHT)
    window = BaseMap(obstacles, 0.0, 8.0, top=TIMED_HEIGHT, window=(1.23, 2.0, 5.5, 7.9))
    i0, j0 = window.offset
    ni, nj = window.clearance.shape
    assert not window.whole and room.whole
    np.testing.assert_array_equal(window.clearance,
                                  room.clearance[i0:i0 + ni, j0:j0 + nj])
    for x, y in ((1.3, 2.01), (5.49, 7.89), (3.0, 4.0)):
        i, j = window.index(x, y)
        assert window.clearance[i, j] == room.clearance[room.index(x, y)]
    assert window.bounds[0] <= 1.23 and window.bounds[2] >= 5.5


@pytest.mark.parametrize("seed", [0, 4])
def test_the_cost_to_go_is_the_same_however_its_work_is_split(seed):
    """The navigator done in parts of 500 cells (as the pilot does it, a part a
    check) equals the one done at once, float for float; both have no cost off
    the free cells."""
    data = scenes.scene_data(seed, 5, "mixed")
    obstacles = scenes._obstacles(data)
    whole = route_navigator(obstacles, 8.0, data["goal"], WAIST)
    whole.advance()
    parts = route_navigator(obstacles, 8.0, data["goal"], WAIST)
    count = 0
    while not parts.advance(500):
        count += 1
    assert count > 10 and whole.ready and parts.ready
    np.testing.assert_array_equal(parts.cost, whole.cost)
    assert not np.isfinite(whole.cost[~(whole.map.clearance > 0)]).any()


def test_a_partial_cost_to_go_is_final_where_it_was_asked_for():
    """`only_from` stops early; that cell's cost is already the full one's."""
    data = scenes.scene_data(1, 3, "floor")
    base_map = BaseMap(scenes._obstacles(data), 0.0, 8.0)
    start = (data["start"]["base_x"], data["start"]["base_y"])
    full = Navigator(base_map, data["goal"], penalty=0.0, slack=0.0)
    early = Navigator(base_map, data["goal"], penalty=0.0, slack=0.0, only_from=start)
    assert early.cost_at(*start) == full.cost_at(*start)
    assert np.isinf(early.cost).sum() > np.isinf(full.cost).sum()


@pytest.mark.parametrize("seed,factor", [(1, 1.0), (3, 1.0), (1, 2.5)])
def test_a_spread_search_makes_the_same_motion_as_one_at_once(seed, factor):
    """Advanced 37 units of work at a time, the search ends with the same motion,
    float for float; at 2.5x scale it goes past the exact search's effort into the
    weighted one, which is spread the same way."""
    data = scaled_scene(scenes.scene_data(seed, 3, "floor"), factor)
    room = 8.0 * factor
    once, spread = _plan(data, room), _plan(data, room, budget=37)
    assert once.motion is not None
    np.testing.assert_array_equal(spread.motion.states, once.motion.states)
    np.testing.assert_array_equal(spread.motion.commands, once.motion.commands)
    assert spread.expansions == once.expansions
    assert once.weighted == (factor > 1.0)


@pytest.mark.parametrize("seed", [0, 1, 4])
def test_a_scene_shifted_into_a_larger_room_is_planned_the_same(seed):
    """The scene moved by (32, 40) m into an 80 m room: the same motion moved by
    as much (to rounding), with the same effort: the planner works on the path's
    window, not on the room."""
    data = scenes.scene_data(seed, 3, "floor")
    small, large = _plan(data, 8.0), _plan(_shifted(data, 32.0, 40.0), 80.0)
    assert large.expansions == small.expansions
    moved = large.motion.states - [32.0, 40.0, 0.0]
    assert moved.shape == small.motion.states.shape
    np.testing.assert_allclose(moved, small.motion.states, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 2])
def test_a_scaled_scene_is_planned_clear_of_the_obstacles_to_the_reach(seed):
    """The scene 2.5x larger (20 m room, path 2.5x): a motion is found, keeps its
    clearance on the whole room's map, and ends within the goal's reach (less the
    slack), as long as the scene's own motion x2.5 at most and no shorter than
    2.5x less the reach."""
    base = scenes.scene_data(seed, 3, "floor")
    data = scaled_scene(base, 2.5)
    plan = _plan(data, 20.0)
    small = _plan(base, 8.0).motion
    motion = plan.motion
    room = BaseMap(scenes._obstacles(data), 0.0, 20.0, top=TIMED_HEIGHT)
    clearance = [room.clearance[room.index(x, y)] for x, y, _ in motion.states]
    assert min(clearance) > TIMED_MARGIN
    goal = np.array(data["goal"])
    reach = horizontal_reach(goal[2]) - timed_slack(goal[2])
    assert np.hypot(*(motion.states[-1, :2] - goal[:2])) <= reach + room.cell
    assert motion.arc[-1] <= 2.5 * small.arc[-1] * 1.2
    assert motion.duration <= 2.5 * small.duration * motion_plan.TIMED_WEIGHT


def test_a_window_without_a_way_grows_to_the_room():
    """A wall across the start's window, open only beyond it: the first window has
    no motion, the grown one does."""
    from mmdrake.sim.config import Box, Obstacle

    wall = Obstacle(name="wall", shape=Box(size=[0.3, 14.0, 1.0]), position=[6.0, 7.0, 0.5])
    plan = ReachPlan([wall], 20.0, [9.0, 5.0, 0.8], (3.0, 5.0, 0.0), WAIST)
    plan.advance()
    assert plan.windows >= 2 and plan.motion is not None
    assert plan.motion.states[:, 1].max() > 14.0 + 0.343


def test_the_planner_benchmark_reports_each_room(tmp_path, capsys):
    """`mmdrake bench --only planner`: a row per room, every plan found, the path
    growing with the room (no time is checked), its REPORT.md section and the target."""
    import json

    from mmdrake.tools.cli import main

    out = tmp_path / "bench"
    assert main(["bench", "--only", "planner", "--quick", "--out", str(out)]) == 0
    report = json.loads((out / "report.json").read_text())
    rows = report["planner"]
    assert [r["room_m"] for r in rows] == [8.0, 20.0, 40.0, 80.0]
    assert all(r["found"] == r["scenes"] == 2 for r in rows)
    lengths = [r["length_median_m"] for r in rows]
    assert lengths == sorted(lengths) and lengths[-1] > 7.0 * lengths[0]
    assert "| 80 m | 2/2 |" in (out / "REPORT.md").read_text()
    assert any(t["target"].startswith("planner:") for t in report["targets"])
    assert "target: planner:" in capsys.readouterr().out


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_the_weighted_search_keeps_off_the_obstacles_where_it_can(seed):
    """With NEAR_COST the weighted search's motion spends far fewer states within
    NEAR_CLEARANCE of an obstacle (a greedy search hugs them, and the reactive
    layer then slows the base until the motion stalls), for little more time."""
    from mmdrake.pilot.motion_plan import NEAR_CLEARANCE, NEAR_COST, MotionSearch

    data = scaled_scene(scenes.scene_data(seed, 3, "floor"), 2.5)
    base_map = BaseMap(scenes._obstacles(data), 0.0, 20.0, top=TIMED_HEIGHT)
    s = data["start"]
    start = (s["base_x"], s["base_y"], s["steer"])
    near, durations = [], []
    for cost in (0.0, NEAR_COST):
        search = MotionSearch(base_map, data["goal"], start, weight=1.15, near_cost=cost)
        search.advance()
        states = search.motion.states
        clearance = np.array([base_map.clearance[base_map.index(x, y)]
                              for x, y, _ in states])
        assert clearance.min() > 0.05
        near.append(int((clearance < NEAR_CLEARANCE).sum()))
        durations.append(search.motion.duration)
    assert near[1] < 0.5 * near[0]
    assert durations[1] <= 1.1 * durations[0]
