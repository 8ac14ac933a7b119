"""The paper's four simulations (section 5.2, figures 4-7) and what a reader would check."""

import numpy as np
import pytest

from mmdrake.core.robot import REACH
from mmdrake.sim.loading import load_scenario, scenario_from_data
from mmdrake.sim.session import run_scenario
from tests.conftest import PAPER

ARM_PARTS = ("limb_upper_arm", "limb_forearm", "limb_gripper", "joint_elbow",
             "joint_wrist", "joint_shoulder")


def base_xy(result):
    r = result.built.robot
    return result.trajectory["q"][:, [r.q_index["base_x"], r.q_index["base_y"]]]


def deviation_from_straight(result):
    """Largest distance of the base path from the straight start-to-end line (m)."""
    xy = base_xy(result)
    a, b = xy[0], xy[-1]
    u = (b - a) / np.linalg.norm(b - a)
    d = xy - a
    return np.max(np.abs(d[:, 0] * u[1] - d[:, 1] * u[0]))


def preshape_measures(result):
    """Per step: base distance to the goal (xy), horizontal arm extension (fraction
    of reach), and preshaping progress (arm joint distance from the start shape as a
    fraction of its final value)."""
    s = result.built.scenario
    T = result.trajectory
    xy = base_xy(result)
    base_distance = np.linalg.norm(xy - np.asarray(s.goal[:2]), axis=1)
    extension = np.linalg.norm(T["tip"][:, :2] - xy, axis=1) / REACH
    arm = T["q"][:, result.built.robot.arm_q]
    moved = np.linalg.norm(arm - arm[0], axis=1)
    return base_distance, extension, moved / moved[-1]


@pytest.mark.parametrize("key", sorted(PAPER))
def test_paper_scenario_reaches_the_goal_without_contact(paper_runs, key):
    r = paper_runs[key]
    assert r.status == "reached", r.report
    assert r.report["final_error"] <= r.built.scenario.stop.goal_tolerance
    assert np.all(np.isfinite(r.trajectory["q"]))
    if r.built.scenario.obstacles:
        assert r.report["min_clearance"] > 0.0
        assert np.all(r.trajectory["clearance"] > 0.0)


@pytest.mark.parametrize("key", ["fig5", "fig6"])
def test_obstacles_bend_the_base_path_and_repel_the_arm(paper_runs, key):
    straight = deviation_from_straight(paper_runs["fig4"])
    bent = deviation_from_straight(paper_runs[key])
    assert bent > straight + 0.1, (bent, straight)
    assert paper_runs[key].report["base_path_length"] > (
        paper_runs["fig4"].report["base_path_length"] + 0.1)
    # The arm came within the obstacle's field (an obstacle near arm height) and
    # was kept clear of it.
    parts = paper_runs[key].report["min_clearance_by_part"]
    influence = paper_runs[key].built.scenario.controller.avoid_obstacles.influence
    arm = min(parts[p] for p in ARM_PARTS)
    assert 0.0 < arm < influence, parts


@pytest.mark.parametrize("key", sorted(PAPER))
def test_the_run_report_splits_the_time_to_goal(paper_runs, key):
    """`drive_time_split_s`: the base's path at top speed plus the time lost at
    each stage of the rate chain is the time to goal, to a step; the paper's
    method has no damper, so it loses nothing there."""
    from mmdrake.core.robot import DRIVE_SPEED_LIMIT
    from mmdrake.sim.session import SPEED_STAGES

    report = paper_runs[key].report
    split = report["drive_time_split_s"]
    assert list(split) == ["top_speed", *SPEED_STAGES]
    assert min(split.values()) >= 0.0
    assert sum(split.values()) == pytest.approx(report["time_to_goal"],
                                                abs=report["control_period"])
    assert split["top_speed"] * DRIVE_SPEED_LIMIT == pytest.approx(
        report["base_path_length"], rel=1e-3)
    assert split["damper"] == 0.0


def test_constant_damping_walks_like_frankenstein(paper_runs):
    """Figure 4 (4.4): with constant, equal damping the arm reaches out at once and
    the base carries it, nearly fully extended, while still far from the goal."""
    base_distance, extension, progress = preshape_measures(paper_runs["fig4"])
    far = base_distance >= 2.0
    assert far.sum() > 50
    assert np.median(extension[far]) > 0.85
    assert progress[np.argmax(base_distance < 2.0)] > 0.5


def test_distance_dependent_damping_preshapes_on_arrival(paper_runs):
    """Figure 7 (4.4, figure 2): the arm keeps near its starting shape while the
    base is far, and finishes preshaping about when the base stops."""
    r = paper_runs["fig7"]
    base_distance, extension, progress = preshape_measures(r)
    base4, extension4, _ = preshape_measures(paper_runs["fig4"])
    far = base_distance >= 2.0
    assert progress[np.argmax(base_distance < 2.0)] < 0.25
    assert np.median(extension[far]) < np.median(extension4[base4 >= 2.0]) - 0.3
    t = r.trajectory["t"]
    drive = np.abs(r.trajectory["rates"][:, 1])
    base_stops = t[np.nonzero(drive > 0.05 * r.built.robot.rate_limits[1])[0][-1]]
    preshaped = t[np.argmax(progress >= 0.9)]
    assert abs(preshaped - base_stops) < 1.5, (preshaped, base_stops)
    # The damping itself has the figure-2 shape along the run.
    fns = r.built.damping.functions()
    assert fns["drive"](0.2) > fns["drive"](3.0) and fns["elbow"](0.2) < fns["elbow"](3.0)


def test_same_scenario_gives_identical_trajectories():
    s = load_scenario(PAPER["fig6"])
    a, b = run_scenario(s), run_scenario(load_scenario(PAPER["fig6"]))
    for key in a.trajectory:
        assert np.array_equal(a.trajectory[key], b.trajectory[key]), key


def test_timed_steps_leave_the_trajectory_unchanged():
    """`time_steps` advances one period at a time and times each: the same run, one
    wall time per control step."""
    s = load_scenario(PAPER["fig5"])
    a, b = run_scenario(s), run_scenario(load_scenario(PAPER["fig5"]), time_steps=True)
    for key in a.trajectory:
        assert np.array_equal(a.trajectory[key], b.trajectory[key]), key
    assert a.step_times is None
    assert len(b.step_times) == b.report["steps"] and np.all(b.step_times > 0)


def test_obstacle_over_the_goal_ends_stuck_not_hung():
    """A table right over the goal: the arm cannot get under it. The run must end
    with a clear status, no NaN, before its time limit."""
    table = {"name": "table", "shape": {"__tag__": "Box", "size": [1.0, 1.0, 0.05]},
             "position": [3.0, 2.0, 0.62]}
    s = scenario_from_data({"goal": [3.0, 2.0, 0.45], "obstacles": [table],
                            "duration": 40.0}, "table")
    r = run_scenario(s)
    assert r.status in ("stuck", "timeout")
    assert r.report["stopped_at"] is None or r.report["stopped_at"] < 40.0
    assert np.all(np.isfinite(r.trajectory["q"]))
    assert r.report["min_clearance"] > 0.0
