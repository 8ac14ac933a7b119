"""The kinematic integrator: synchro-drive mapping, limits (paper 4 step 5, 5.1)."""

import numpy as np
import pytest

from mmdrake.core.integrator import SynchroDriveIntegrator
from mmdrake.core.robot import make_robot_plant


@pytest.fixture(scope="module")
def robot():
    return make_robot_plant()[1]


def test_constant_drive_and_steer_moves_on_a_line(robot):
    integ = SynchroDriveIntegrator(robot, 0.01)
    q = robot.default_positions()
    q[robot.q_index["steer"]] = 0.7
    x0 = q.copy()
    plant = robot.plant
    context = plant.CreateDefaultContext()
    for _ in range(300):
        q = integ.step(q, [0.0, 0.8] + [0.0] * 5)
        plant.SetPositions(context, q)
        R = plant.GetBodyByName("base").EvalPoseInWorld(context).rotation().matrix()
        np.testing.assert_array_equal(R, np.eye(3))  # the body never rotates
    d = np.array([q[robot.q_index["base_x"]] - x0[robot.q_index["base_x"]],
                  q[robot.q_index["base_y"]] - x0[robot.q_index["base_y"]]])
    np.testing.assert_allclose(d, 0.8 * 3.0 * np.array([np.cos(0.7), np.sin(0.7)]),
                               atol=1e-12)


def test_turning_while_driving_follows_the_exact_arc(robot):
    integ = SynchroDriveIntegrator(robot, 0.01)
    q = robot.default_positions()
    v, w = 1.0, 0.5
    for _ in range(200):
        q = integ.step(q, [w, v] + [0.0] * 5)
    t = 2.0
    x, y = q[robot.q_index["base_x"]], q[robot.q_index["base_y"]]
    np.testing.assert_allclose([x, y], [v / w * np.sin(w * t), v / w * (1 - np.cos(w * t))],
                               atol=1e-12)
    assert q[robot.q_index["steer"]] == pytest.approx(w * t)


def test_speed_and_position_limits_are_never_exceeded(robot):
    integ = SynchroDriveIntegrator(robot, 0.01)
    rng = np.random.default_rng(7)
    q = robot.default_positions()
    hit = np.zeros(5, dtype=bool)
    for k in range(2000):
        rates = rng.normal(loc=20.0 if k < 1000 else -20.0, scale=50.0, size=7)
        q1 = integ.step(q, rates)
        hit |= (q1[robot.arm_q] == robot.q_lower[robot.arm_q]) | (
            q1[robot.arm_q] == robot.q_upper[robot.arm_q])
        assert np.all(q1 >= robot.q_lower) and np.all(q1 <= robot.q_upper)
        dq = (q1 - q) / 0.01
        arm = np.abs(dq[robot.arm_q])
        assert np.all(arm <= robot.rate_limits[2:] + 1e-9)
        drive = np.hypot(dq[robot.q_index["base_x"]], dq[robot.q_index["base_y"]])
        assert drive <= robot.rate_limits[1] + 1e-9
        assert abs(dq[robot.q_index["steer"]]) <= robot.rate_limits[0] + 1e-9
        q = q1
    # The walk pushed every arm joint into a limit, so the clipping was exercised.
    assert hit.all()


def test_non_finite_command_is_refused(robot):
    integ = SynchroDriveIntegrator(robot, 0.01)
    with pytest.raises(RuntimeError, match="non-finite"):
        integ.step(robot.default_positions(), [np.nan] + [0.0] * 6)
