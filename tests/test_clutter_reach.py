"""Clutter of 20 obstacles (issue 22): what counts as reachable (the room's floor,
the turret), the timed motion's search finished before the start, a final
pose found where the base gets to, the lowest goals' reach, and a carried final
pose unfolded along a way planned in joint space."""

import numpy as np
import pytest

from mmdrake.core.robot import MIN_CONTACT_FREE_GOAL_HEIGHT
from mmdrake.pilot import carry
from mmdrake.pilot.motion_plan import plan_to_reach, timed_slack
from mmdrake.pilot.navigator import BaseMap, goal_region
from mmdrake.pilot.state import PRESTART_PLAN
from mmdrake.sim import config as sc
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.carried import CARRIED_TARGET, TIGHT_MARGIN, carried_plan
from mmdrake.sim.session import run_scenario
from mmdrake.tools import reachability, scenes

WAIST = 3.054 - 0.35  # the pilot's waist limit (the joint's, less the joint-limit margin)


def _box(name, center, size):
    return {"name": name, "shape": {"__tag__": "Box", "size": list(size)},
            "position": list(center)}


def _walled(x_wall: float, blocks):
    """An 8 m room, the start at x 1, the goal at x 6, a wall across x = x_wall
    made of `blocks` (y from, y to, z from, z to)."""
    return {"room": {"size": [8.0, 8.0]}, "start": {"base_x": 1.0, "base_y": 4.0},
            "goal": [6.0, 4.0, 0.8],
            "obstacles": [_box(f"w{i}", (x_wall, (y0 + y1) / 2, (z0 + z1) / 2),
                               (0.3, y1 - y0, z1 - z0))
                          for i, (y0, y1, z0, z1) in enumerate(blocks)]}


def test_a_way_only_round_the_room_s_edge_is_no_way():
    # The wall runs from 0.2 m inside the room's side to its other side: the base
    # passes only with its centre outside the floor.
    assert not reachability.base_reachable(_walled(3.5, [(0.2, 8.0, 0.0, 1.0)]))
    assert reachability.base_reachable(_walled(3.5, [(0.9, 8.0, 0.0, 1.0)]))


def test_the_turret_meets_what_hangs_below_the_shoulder():
    floor = [(0.0, 3.4, 0.0, 1.0), (4.6, 8.0, 0.0, 1.0)]  # a door 1.2 m wide
    # Hanging over the door, above the base's top (0.61 m): below the turret's top
    # it closes the door, above it (the arm folded low) it does not.
    low = _walled(3.5, floor + [(3.4, 4.6, 0.7, 1.4)])
    high = _walled(3.5, floor + [(3.4, 4.6, reachability.TURRET_TOP + 0.02, 1.4)])
    assert not reachability.base_reachable(low)
    assert reachability.base_reachable(high)
    assert reachability.base_reachable(_walled(3.5, floor))


def test_clutter_scenes_without_a_way_inside_the_room_are_unreachable():
    # Tuned seeds 9 and 18 (K = 20): a way only outside the room; 111: only under an
    # obstacle hanging 0.84 m up, through the turret.
    for seed in (9, 18, 111):
        assert not scenes.reachable(scenes.scene_data(seed, 20, "clutter"))
    assert scenes.reachable(scenes.scene_data(13, 20, "clutter"))


def test_a_clutter_search_finishes_before_the_start():
    s = scenes.make_scene(13, 20, "clutter")
    plan = plan_to_reach(sc.static_obstacles(s), 8.0, s.goal,
                         (s.start.base_x, s.start.base_y, s.start.steer), WAIST)
    assert not plan.advance(10000)  # the former budget
    assert plan.advance(PRESTART_PLAN - 10000) and plan.motion is not None
    assert plan.motion.duration > 5.0


def test_joined_places_are_in_reach_and_joined():
    door = _walled(3.5, [(0.0, 3.4, 0.0, 1.0), (4.6, 8.0, 0.0, 1.0)])
    obstacles = reachability.obstacles_of(door)
    base_map = BaseMap(obstacles, 0.0, 8.0)
    places = carry.joined_places(base_map, (6.0, 4.0, 0.8), (1.0, 4.0), 0.05)
    assert len(places) > 10
    assert np.all(np.hypot(places[:, 0] - 6.0, places[:, 1] - 4.0) <= 0.66)
    walled_in = carry.joined_places(base_map, (6.0, 4.0, 0.8), (1.0, 4.0), 0.7)
    assert len(walled_in) == 0  # the door, 1.2 m wide, is closed at that margin


def test_a_carried_final_pose_where_the_base_gets_to():
    # Held-out seed 113 (K = 20): the IK's guesses round the goal all land where the
    # carried base does not get; guessed from the places it gets to, a pose is
    # found and the motion goes to it.
    s = scenes.make_scene(113, 20, "clutter")
    built = build_diagram(s)
    start = (s.start.base_x, s.start.base_y, s.start.steer)
    events = []
    final, plan = carried_plan(built.robot, s, sc.static_obstacles(s), 8.0, start,
                               WAIST, events)
    assert final is not None and plan.motion is not None
    end = plan.motion.states[-1, :2]
    assert np.hypot(*(end - final.base)) <= CARRIED_TARGET
    assert [e.action for e in events] == ["final pose"]


def test_a_carried_final_pose_in_a_tight_place_is_driven_to():
    # Held-out seed 119 (K = 20): the pose's place is 2-3 cm clear of the obstacles
    # round it; a motion ending 0.24 m short left the base stuck on the way in.
    r = run_scenario(scenes.make_scene(119, 20, "clutter"))
    assert r.status == "reached" and r.report["min_clearance"] > 0.0


def test_the_lowest_goals_keep_places_to_reach_them_from():
    # Below the base's top the base keeps off the goal's spot; at the lowest heights
    # the arm reaches, the slack would leave no place between that and the reach.
    base_map = BaseMap([], 0.0, 8.0)
    for z in (MIN_CONTACT_FREE_GOAL_HEIGHT, 0.4466, 0.4509):
        assert goal_region(base_map, (4.0, 4.0, z), timed_slack(z), WAIST).any()
    # Where it left a ring, the slack is what it was.
    assert timed_slack(0.46) == pytest.approx(0.05 + 0.1 * 0.14 / 0.155)
    assert timed_slack(0.7) == 0.05


def test_a_carried_final_pose_unfolds_along_a_way_planned_in_joint_space():
    # Held-out seed 310 (K = 20): every pose the IK finds has the waist near its
    # limit and an arm that meets an obstacle unfolding straight from upright; the
    # goal's reach the carried base gets to is in the waist's blind sector.
    s = scenes.make_scene(310, 20, "clutter")
    built = build_diagram(s)
    robot = built.robot
    start = (s.start.base_x, s.start.base_y, s.start.steer)
    events = []
    final, plan = carried_plan(robot, s, sc.static_obstacles(s), 8.0, start, WAIST,
                               events)
    assert final is not None and plan.motion is not None and final.path
    first, last = final.waypoint(0), final.waypoint(len(final.path) - 1)
    assert np.allclose(first[0], final.base) and np.allclose(first[1][1:4], 0.0)
    assert np.allclose(last[1], final.arm) and np.allclose(last[0], final.base)
    end = plan.motion.states[-1, :2]  # in a cell of the place's (the pilot: 1.5x)
    assert np.hypot(*(end - final.base)) <= 1.5 * CARRIED_TARGET
    assert "joint space" in events[0].reason
    built.release()
    r = run_scenario(s)
    assert r.status == "reached" and r.report["min_clearance"] > 0.0


def test_a_carried_motion_at_the_tight_margin_where_none_keeps_the_wider_ones():
    # Seed 216 (K = 20): the way under the hanging obstacles keeps 2 cm of the
    # tucked arm's column and the base's footprint, not 3.
    s = scenes.make_scene(216, 20, "clutter")
    built = build_diagram(s)
    start = (s.start.base_x, s.start.base_y, s.start.steer)
    known = sc.static_obstacles(s)
    base_map = carry.CarryMap(known, 0.0, 8.0)
    slack = timed_slack(s.goal[2])
    assert carry.blocked(base_map, s.goal, start, carry.CARRY_MARGIN, slack, WAIST)
    events = []
    final, plan = carried_plan(built.robot, s, known, 8.0, start, WAIST, events)
    built.release()
    assert final is None and plan.motion is not None
    assert f"{TIGHT_MARGIN:.2f} m clear" in events[0].reason
    r = run_scenario(s)
    assert r.status == "reached" and r.report["min_clearance"] > 0.0
