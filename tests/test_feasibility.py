"""Feasibility as a check: collision-free inverse kinematics finds a final pose
when one exists (a goal inside a shelf's cubby) and none when none does (a goal
inside a closed box, or below the lowest contact-free height)."""

import numpy as np
import pytest

from mmdrake.core.robot import MIN_CONTACT_FREE_GOAL_HEIGHT, horizontal_reach
from mmdrake.sim import config as sc
from mmdrake.sim import feasibility
from mmdrake.tools import reachability, scenes
from mmdrake.tools.scene_structures import SHELF_CUBBY


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_goal_inside_a_cubby_has_a_collision_free_pose_with_the_tip_on_it(seed):
    data = scenes.scene_data(seed, 0, "shelf")
    s = scenes.make_scene(seed, 0, "shelf")
    goal = np.array(s.goal)
    q = feasibility.scenario_final_configuration(s)
    assert q is not None
    # A fresh world of the same obstacles: SceneGraph's signed distances over every
    # queried pair (robot-obstacle and the robot's own pairs) are clear.
    check = feasibility.ReachProblem(s.obstacles, s.room.size)
    assert check.min_distance(q) >= feasibility.CLEARANCE - 1e-3
    assert np.all(np.abs(check.tip(q) - goal) <= feasibility.TOLERANCE + 1e-3)
    # The goal really is inside the cubby: under its ceiling board, above its floor,
    # behind the open front, and the base stands outside the shelf.
    plinth = next(ob for ob in data["obstacles"] if ob["name"] == "shelf_plinth")
    floor = plinth["shape"]["size"][2]
    assert floor < goal[2] < floor + SHELF_CUBBY[2]
    base = q[[check.robot.q_index["base_x"], check.robot.q_index["base_y"]]]
    assert np.linalg.norm(base - goal[:2]) <= horizontal_reach(goal[2]) + 1e-6
    lo = np.array(plinth["position"][:2]) - np.array(plinth["shape"]["size"][:2]) / 2
    hi = np.array(plinth["position"][:2]) + np.array(plinth["shape"]["size"][:2]) / 2
    assert np.all((lo < goal[:2]) & (goal[:2] < hi))
    assert scenes.reachable(data)
    # Deterministic: the same scene gives the same pose.
    assert np.array_equal(q, feasibility.scenario_final_configuration(s))


def _closed_box(centre, inner=0.4, wall=0.02):
    """Six boards round a hollow cube."""
    out = []
    for axis in range(3):
        for side in (-1, 1):
            p = np.array(centre, dtype=float)
            p[axis] += side * (inner + wall) / 2
            size = [inner + 2 * wall] * 3
            size[axis] = wall
            out.append(sc.Obstacle(name=f"board_{axis}_{side}", shape=sc.Box(size=size),
                                   position=p.tolist()))
    return out


def test_a_goal_inside_a_closed_box_has_no_pose_though_the_cheap_checks_pass():
    goal = [4.0, 4.0, 0.7]
    assert feasibility.final_configuration(_closed_box(goal), goal,
                                           start=(1.5, 1.5)) is None
    # The same hollow box with its front board removed: a cubby, reachable.
    open_box = [ob for ob in _closed_box(goal) if ob.name != "board_0_-1"]
    assert feasibility.final_configuration(open_box, goal, start=(1.5, 4.0)) is not None
    data = {"goal": goal, "room": {"size": [8.0, 8.0]},
            "start": {"base_x": 1.5, "base_y": 1.5},
            "obstacles": [{"name": ob.name, "shape": {"__tag__": "Box",
                                                      "size": ob.shape.size},
                           "position": ob.position} for ob in _closed_box(goal)]}
    assert reachability.arm_reachable(data) and reachability.base_reachable(data)
    assert not reachability.reachable(data)


def test_goals_below_the_contact_free_height_have_no_pose_and_the_height_rule_agrees():
    for z, expected in ((MIN_CONTACT_FREE_GOAL_HEIGHT - 0.02, False),
                        (MIN_CONTACT_FREE_GOAL_HEIGHT + 0.03, True)):
        goal = [4.0, 4.0, z]
        q = feasibility.final_configuration([], goal, start=(2.0, 2.0))
        assert (q is not None) is expected
        assert reachability.arm_reachable({"goal": goal}) is expected


def test_the_run_report_says_whether_a_failed_goal_was_feasible():
    from mmdrake.sim.loading import scenario_from_data
    from mmdrake.sim.session import run_scenario, summary_line

    goal = [4.0, 4.0, 0.7]
    boards = [{"name": ob.name, "shape": {"__tag__": "Box", "size": ob.shape.size},
               "position": ob.position} for ob in _closed_box(goal)]
    s = scenario_from_data({"name": "boxed", "goal": goal, "obstacles": boards,
                            "start": {"base_x": 1.5, "base_y": 1.5}, "duration": 0.5,
                            "room": {"size": [8.0, 8.0]}}, source="boxed")
    report = run_scenario(s).report
    assert report["status"] != "reached" and report["goal_feasible"] is False
    assert "the goal is unreachable" in summary_line(report)
    s.obstacles = s.obstacles[1:]   # the front board off: a cubby
    report = run_scenario(s).report
    assert report["status"] != "reached" and report["goal_feasible"] is True
