"""The pilot's timed motion of the base (motion_plan.plan_base_motion) and its
driving: the plan is a motion the synchro-drive can drive, within its limits and
clear of the obstacles, no faster than the lower bounds allow; the pilot drives
the base along it."""

import math

import numpy as np
import pytest

from mmdrake.core.robot import (
    BASE_HEIGHT,
    DRIVE_SPEED_LIMIT,
    STEER_RATE_LIMIT,
    horizontal_reach,
)
from mmdrake.pilot.motion_plan import plan_base_motion
from mmdrake.pilot.navigator import BaseMap
from mmdrake.sim.config import Box, Obstacle, PilotConfig
from mmdrake.sim.loading import load_scenario
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes
from tests.test_escapes import ROOT

SCENES = [(3, "floor", 12), (3, "spheres", 11), (5, "floor", 4), (1, "floor", 7)]


def _plan(data, top=1.2, margin=0.05, slack=0.05):
    base_map = BaseMap(scenes._obstacles(data), 0.0, scenes.ROOM, top=top)
    start = (data["start"]["base_x"], data["start"]["base_y"], data["start"]["steer"])
    return base_map, plan_base_motion(base_map, data["goal"], start, margin=margin,
                                      slack=slack)


@pytest.mark.parametrize("k,family,seed", SCENES)
def test_the_motion_is_what_its_commands_drive_within_the_limits(k, family, seed):
    """Integrating the commands (drive along the wheels at u, the wheels turning at
    r), 100 substeps a state, gives the planned states; |u| <= 1.22 m/s and
    |r| <= 75 deg/s throughout."""
    data = scenes.scene_data(seed, k, family)
    _, motion = _plan(data)
    u, r = motion.commands[:, 0], motion.commands[:, 1]
    assert np.all(np.abs(u) <= DRIVE_SPEED_LIMIT + 1e-12)
    assert np.all(np.abs(r) <= STEER_RATE_LIMIT + 1e-12)
    x = motion.states[0].copy()
    worst = 0.0
    for state, (speed, rate) in zip(motion.states[1:], motion.commands[:-1], strict=True):
        for _ in range(100):
            h = motion.dt / 100
            x += [speed * math.cos(x[2]) * h, speed * math.sin(x[2]) * h, rate * h]
        worst = max(worst, float(np.hypot(*(x[:2] - state[:2]))))
        assert x[2] == pytest.approx(state[2], abs=1e-9)
    assert worst < 2e-3  # Euler's error over the whole motion, not a gap in it


@pytest.mark.parametrize("k,family,seed", SCENES)
def test_the_motion_keeps_its_margin_and_ends_within_reach(k, family, seed):
    """Every state keeps 0.05 m of clearance on the map of every obstacle reaching
    below 1.2 m, and the motion stops at the first one within the arm's reach of
    the goal, less the slack."""
    data = scenes.scene_data(seed, k, family)
    base_map, motion = _plan(data)
    clearance = [base_map.clearance[base_map.index(x, y)] for x, y, _ in motion.states]
    assert min(clearance) > 0.05
    goal = np.array(data["goal"])
    distance = np.hypot(*(motion.states[:, :2] - goal[:2]).T)
    reach = horizontal_reach(goal[2]) - 0.05
    assert distance[-1] <= reach + base_map.cell
    assert np.all(distance[:-1] > reach - base_map.cell)


@pytest.mark.parametrize("k,family,seed", SCENES)
def test_no_motion_beats_the_lower_bounds(k, family, seed):
    """The bounds hold for any motion of the base: the straight one (T_lb), the one
    that counts the wheels' start angle (T_steer) and the one that counts the
    obstacles (T_route); the plan, with clearance and slack, is no faster."""
    data = scenes.scene_data(seed, k, family)
    _, motion = _plan(data, top=BASE_HEIGHT)
    assert motion.duration >= scenes.steering_time_lower_bound(data) - 1e-9
    assert motion.duration >= scenes.route_time_lower_bound(data) - 1e-9
    assert motion.duration >= scenes.time_lower_bound(data) - 1e-9


def test_in_free_space_with_the_wheels_on_the_line_it_drives_straight_at_top_speed():
    """No obstacle and the wheels already on the goal's line: the plan drives at
    1.22 m/s all the way, within 5 cm of the straight line, hardly turning, and
    takes the straight bound (to the reach less the slack) to within one state."""
    data = {"start": {"base_x": 1.0, "base_y": 2.0, "steer": 0.0}, "goal": [5.0, 2.0, 0.8],
            "obstacles": []}
    _, motion = _plan(data)
    assert np.all(motion.commands[:-1, 0] == DRIVE_SPEED_LIMIT)
    assert np.mean(motion.commands[:-1, 1] != 0.0) < 0.15
    assert np.ptp(motion.states[:, 1]) < 0.05
    assert motion.duration == pytest.approx(scenes.time_lower_bound(data) + 0.05 / 1.22,
                                            abs=motion.dt)


def test_a_wall_across_the_way_is_driven_round_and_a_walled_goal_has_no_motion():
    wall = Obstacle(name="wall", shape=Box(size=[0.2, 3.0, 1.0]), position=[3.0, 2.0, 0.5])
    base_map = BaseMap([wall], 0.0, 5.0)
    motion = plan_base_motion(base_map, [4.5, 2.0, 0.8], (1.0, 2.0, 0.0))
    y = motion.states[:, 1]
    assert y.max() > 3.5 + 0.343 or y.min() < 0.5 - 0.343  # round an end of the wall
    sides = (([4.0, 3.0], [2.2, 0.2]), ([4.0, 1.0], [2.2, 0.2]),
             ([3.0, 2.0], [0.2, 2.2]), ([5.0, 2.0], [0.2, 2.2]))
    ring = [Obstacle(name=f"c{i}", shape=Box(size=[s[0], s[1], 1.0]), position=[*p, 0.5])
            for i, (p, s) in enumerate(sides)]
    assert plan_base_motion(BaseMap(ring, 0.0, 8.0), [4.0, 2.0, 0.8],
                            (1.0, 2.0, 0.0)) is None


def test_the_pilot_drives_the_base_along_its_timed_motion():
    """scenarios/pilot_timed.yaml: the base follows the planned motion within a few
    centimetres until the pilot hands it back, and the goal is reached sooner than
    with the reactive base (the same pocket, `plan_first: false`), contact-free."""
    timed = run_scenario(load_scenario(ROOT / "scenarios" / "pilot_timed.yaml"))
    reactive = run_scenario(load_scenario(ROOT / "scenarios" / "pilot_pocket.yaml"))
    assert timed.status == "reached" and reactive.status == "reached"
    events = timed.report["pilot_events"]
    assert events[1]["action"] == "route" and "timed motion" in events[1]["reason"]
    assert not {"escapes on", "route stalled"} & {e["action"] for e in events}
    motion = timed.built.pilot.planned_motion
    robot = timed.built.robot
    q, t = timed.trajectory["q"], timed.trajectory["t"]
    done = [e["time"] for e in events if e["action"] == "route done"]
    driven = t <= (done[0] if done else t[-1])
    xy = q[driven][:, [robot.q_index["base_x"], robot.q_index["base_y"]]]
    off = np.min(np.hypot(xy[:, None, 0] - motion.states[None, :, 0],
                          xy[:, None, 1] - motion.states[None, :, 1]), axis=1)
    assert off.max() < 0.05
    assert timed.report["time_to_goal"] < reactive.report["time_to_goal"] - 2.0
    assert timed.report["min_clearance"] > 0.0
    assert timed.report["min_self_clearance"] > 0.0


def test_the_pilot_hands_a_stalled_timed_motion_back_to_the_schemas():
    """A base that does not move along its timed motion (here held in place) is
    handed back after the patience (1.5 s) twice (the arm tucked after the first):
    the stall is the schemas' to handle."""
    from pydrake.systems.analysis import Simulator

    from mmdrake.core.robot import make_robot_plant
    from mmdrake.pilot.motion_plan import TimedMotion
    from mmdrake.pilot.supervisor import Pilot

    _, robot = make_robot_plant()
    states = np.column_stack([np.linspace(0.0, 2.0, 41), np.zeros(41), np.zeros(41)])
    commands = np.column_stack([np.full(41, 1.0), np.zeros(41)])
    motion = TimedMotion(0.05, states, commands)
    pilot = Pilot(PilotConfig(), robot, [3.0, 0.0, 0.6], motion_plan=lambda: motion)
    simulator = Simulator(pilot)
    context = simulator.get_mutable_context()
    pilot.GetInputPort("position").FixValue(context, np.zeros(robot.nq))
    pilot.GetInputPort("goal_distance").FixValue(context, [3.0])
    simulator.AdvanceTo(0.05)
    command = pilot.GetOutputPort("base_command").Eval(pilot.GetMyContextFromRoot(
        simulator.get_context()))
    assert command[2] == 1.0 and command[1] == pytest.approx(1.0)
    simulator.AdvanceTo(4.0)
    events = pilot.events(simulator.get_context())
    # Stalled 2 m short: first the arm tucked for the rest of the motion (`retuck`;
    # upright here already), then, stalled again, handed back.
    assert [e.action for e in events] == ["route", "tuck", "route stalled"]
    assert 1.5 <= events[1].time <= 1.6 + 1e-9
    assert 3.0 <= events[2].time <= 3.2 + 1e-9
    command = pilot.GetOutputPort("base_command").Eval(context)
    assert list(command) == [0.0, 0.0, 0.0]
