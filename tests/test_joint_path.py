"""A way planned in joint space to a pose in reserve where the straight way from
the tucked arm is blocked (issue 22): collision-free, within the joints' limits,
moving the base or the arm at a time, the same each time; the pilot hands its
waypoints out one after the other; clutter seed 6 reached along it."""

import dataclasses

import numpy as np
import pytest
from test_pilot_stages import RULES, plans, reading, state

from mmdrake.pilot.final_pose import PATH_START, VIA_DONE, fallback_start, place
from mmdrake.pilot.stages import step
from mmdrake.pilot.state import FinalPose, Stage
from mmdrake.sim import config as sc
from mmdrake.sim.carried import FINAL_CLEARANCE, folded
from mmdrake.sim.feasibility import ReachProblem
from mmdrake.sim.joint_path import plan_path
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes

END = np.array([1.279, 3.892])  # where seed 6's timed motion ends, the arm tucked
WAIST = -1.843  # rad: the tucked arm's waist there


@pytest.fixture(scope="module")
def seed6():
    s = scenes.make_scene(6, 20, "clutter")
    problem = ReachProblem(sc.static_obstacles(s), s.room.size)
    q = problem.solve(s.goal, clearance=FINAL_CLEARANCE, seed=0, tries=3, bases=[END],
                      within=(*END, 0.15))
    robot = problem.robot
    start = q.copy()
    start[[robot.q_index["base_x"], robot.q_index["base_y"]]] = END
    start[robot.arm_q[:-1]] = 0.0
    start[robot.q_index["waist"]] = WAIST
    return problem, start, q


def test_the_straight_way_is_blocked_and_a_planned_one_is_clear(seed6):
    problem, start, goal = seed6
    robot = problem.robot
    assert problem.min_distance(start) > FINAL_CLEARANCE
    assert not problem.unfolds(goal, folded(goal[robot.arm_q]), FINAL_CLEARANCE)
    path = plan_path(problem, start, goal, FINAL_CLEARANCE)
    assert path is not None
    assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
    lo, hi = robot.q_lower[robot.arm_q], robot.q_upper[robot.arm_q]
    base = [robot.q_index["base_x"], robot.q_index["base_y"]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        arm_a, arm_b = a[robot.arm_q], b[robot.arm_q]
        # The base or the arm moves, not both (the pilot drives them apart).
        assert np.array_equal(a[base], b[base]) or np.array_equal(arm_a, arm_b)
        assert np.all(arm_b >= lo) and np.all(arm_b <= hi)
        for f in np.linspace(0.0, 1.0, 25):  # denser than the planner's checks
            assert problem.min_distance(a + (b - a) * f) > FINAL_CLEARANCE - 0.005


def test_the_path_is_the_same_each_time_and_bounded_by_its_budget(seed6):
    problem, start, goal = seed6
    first = plan_path(problem, start, goal, FINAL_CLEARANCE, seed=3)
    assert np.array_equal(first, plan_path(problem, start, goal, FINAL_CLEARANCE, seed=3))
    assert plan_path(problem, start, goal, FINAL_CLEARANCE, budget=20) is None


PATH = ((2.0, 0.0, -1.6, 0.0, 0.0, 0.0, 0.0), (2.1, 0.0, -1.6, 0.0, 0.0, 0.0, 0.0),
        (2.1, 0.0, -1.6, 1.0, 1.0, 0.5, 0.0))
POSE = FinalPose(base=(2.1, 0.0), arm=(-1.6, 1.0, 1.0, 0.5, 0.0), approach=(2.1, 0.0),
                 carry=(-1.6, 0.0, 0.0, 0.0, 0.0), path=PATH)


def test_a_path_pose_is_handed_only_as_the_timed_motion_ends_near_its_start():
    p = plans()
    p.fallback = POSE
    s = state(Stage.TIMED)
    at_start = reading(3.0, base=(2.0, 0.0))
    assert fallback_start(s, at_start, p) is None  # a stall elsewhere: not from there
    away = reading(3.0, base=(2.0 - PATH_START - 0.05, 0.0))
    assert fallback_start(s, away, p, wound=True) is None
    new, events = fallback_start(s, at_start, p, wound=True)
    assert new.stage == Stage.CONFIGURE and new.via == 0
    assert "planned in joint space" in events[0].reason


def test_the_waypoints_are_handed_out_one_after_the_other():
    p = plans()
    p.fallback = POSE
    s = state(Stage.CONFIGURE, route_best=1.0, route_time=3.0)
    assert place(Stage.CONFIGURE, p, 1) == (2.1, 0.0)
    far = dataclasses.replace(reading(3.1, base=(2.0, 0.0)), via_offset=0.5)
    new, _ = step(s, far, RULES, p)
    assert new.stage == Stage.CONFIGURE and new.via == 0
    near = dataclasses.replace(far, via_offset=VIA_DONE / 2)
    new, _ = step(new, near, RULES, p)
    assert new.stage == Stage.CONFIGURE and new.via == 1
    # No progress toward a waypoint for the patience: the base driven to the place.
    new, _ = step(new, dataclasses.replace(far, time=3.2), RULES, p)
    assert new.stage == Stage.CONFIGURE and new.via == 1
    stuck = dataclasses.replace(far, time=3.2 + RULES.patience)
    assert step(new, stuck, RULES, p)[0].stage == Stage.INSERT


def test_clutter_seed_6_reached_along_a_planned_path():
    # Seed 6 (K = 20): the timed motion ends tucked under hanging spheres where no
    # pose unfolds straight from the tucked arm; it stalled without the path.
    r = run_scenario(scenes.make_scene(6, 20, "clutter"))
    assert r.status == "reached" and r.report["min_clearance"] > 0.0
    assert any("planned in joint space" in e["reason"]
               for e in r.report["pilot_events"])
