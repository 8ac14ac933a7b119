"""The move-to-configuration schema: joint pseudo-torques toward a target pose,
carried through MoveRobot's J^T f onto exactly the arm's joints."""

import numpy as np
import pytest

from mmdrake.core.move_robot import MoveRobot
from mmdrake.core.robot import ARM_JOINTS, make_robot_plant
from mmdrake.extensions.move_to_configuration import (
    RAMP,
    MoveToConfiguration,
    arm_target,
    fixed_target_schema,
)
from mmdrake.sim.loading import scenario_from_data
from mmdrake.sim.session import run_scenario


@pytest.fixture(scope="module")
def parts():
    _, robot = make_robot_plant()
    return robot, MoveRobot(robot, 1)


def _evaluate(robot, schema, q, target, scale=None):
    ctx = schema.CreateDefaultContext()
    schema.GetInputPort("position").FixValue(ctx, q)
    schema.GetInputPort("target").FixValue(ctx, target)
    if scale is not None:
        schema.GetInputPort("gain_scale").FixValue(ctx, [scale])
    return (schema.GetOutputPort("wrenches").Eval(ctx),
            schema.GetOutputPort("configuration_error").Eval(ctx)[0])


def test_the_pull_points_at_the_target_on_the_arm_joints_alone(parts):
    robot, move_robot = parts
    schema = MoveToConfiguration(robot, gain=1.5)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = robot.positions_from_dict({"base_x": rng.uniform(0, 8),
                                       "base_y": rng.uniform(0, 8),
                                       "steer": rng.uniform(-3, 3)})
        q[robot.arm_q] = rng.uniform(-1.5, 1.5, 5)
        target = rng.uniform(-1.5, 1.5, 5)
        wrenches, error = _evaluate(robot, schema, q, target)
        e = target - q[robot.arm_q]
        assert error == pytest.approx(np.linalg.norm(e))
        tau = move_robot.generalized_pseudo_forces(q, wrenches)
        # Nothing on the base's x, y or the wheels; on the arm, gain along e.
        assert np.allclose(tau[[robot.v_index[n] for n in ("base_x", "base_y", "steer")]],
                           0.0, atol=1e-9)
        arm = tau[robot.arm_v]
        assert arm @ e > 0
        assert np.allclose(arm, 1.5 * e / max(np.linalg.norm(e), RAMP), atol=1e-9)
        rates = move_robot.rate_pseudo_torques(q, wrenches)
        assert rates[0] == pytest.approx(0.0, abs=1e-9)   # no steering
        assert rates[1] == pytest.approx(0.0, abs=1e-9)   # no drive


def test_the_pull_vanishes_at_the_target_and_fades_near_it(parts):
    robot, move_robot = parts
    schema = MoveToConfiguration(robot)
    q = robot.positions_from_dict({"shoulder": 0.6, "elbow": 0.5, "wrist_tilt": 0.3})
    wrenches, error = _evaluate(robot, schema, q, arm_target(robot, q))
    assert len(wrenches) == 0 and error == 0.0
    assert not move_robot.generalized_pseudo_forces(q, wrenches).any()
    sizes = []
    for step in (0.4, 0.1, 0.05, 0.01):
        target = arm_target(robot, q) + step * np.array([1, -1, 1, 0, 0]) / np.sqrt(3)
        tau = move_robot.generalized_pseudo_forces(q, _evaluate(robot, schema, q,
                                                                target)[0])
        sizes.append(np.linalg.norm(tau[robot.arm_v]))
    # Constant size far off (eq. 2's pull), proportional to the error within RAMP.
    assert sizes[0] == pytest.approx(1.0) and sizes[1] == pytest.approx(1.0)
    assert sizes[2] == pytest.approx(0.5) and sizes[3] == pytest.approx(0.1)


def test_the_gain_scale_input_scales_and_switches_it_off(parts):
    robot, move_robot = parts
    schema = MoveToConfiguration(robot, gain=2.0)
    q = robot.positions_from_dict({"shoulder": 0.2})
    target = np.array([0.5, 1.0, 0.3, 0.2, 0.1])
    arm = {}
    for scale in (None, 0.0, 0.5, 2.0):
        wrenches, _ = _evaluate(robot, schema, q, target, scale)
        arm[scale] = move_robot.generalized_pseudo_forces(q, wrenches)[robot.arm_v]
    assert np.linalg.norm(arm[None]) == pytest.approx(2.0)
    assert not arm[0.0].any()
    assert np.allclose(arm[0.5], 0.5 * arm[None]) and np.allclose(arm[2.0], 2 * arm[None])


def test_wired_as_a_user_schema_the_arm_settles_on_the_target_and_the_base_stays():
    """Phase 2's wiring, shown with build_diagram's user schemas: the pull is the
    only one (move-to-goal's gain 0, no pilot); the arm ends on the target."""
    data = {"name": "configuration", "goal": [6.0, 6.0, 0.7],
            "start": {"base_x": 2.0, "base_y": 2.0, "shoulder": 0.15, "elbow": 0.3},
            "room": {"size": [8.0, 8.0]}, "duration": 3.0, "pilot": {"enabled": False},
            "controller": {"move_to_goal": {"gain": 0.0, "steer_gain": 0.0}}}
    s = scenario_from_data(data, source="configuration")
    target = np.array([0.8, 1.0, 0.6, 0.4, 0.2])
    result = run_scenario(s, extra_schemas=[lambda bc: fixed_target_schema(bc.robot,
                                                                          target)])
    robot = result.built.robot
    q = result.trajectory["q"]
    assert np.abs(q[-1, robot.arm_q] - target).max() < 0.01
    assert np.allclose(q[-1, [robot.q_index["base_x"], robot.q_index["base_y"]]],
                       [2.0, 2.0], atol=1e-6)
    assert len(ARM_JOINTS) == len(target)
