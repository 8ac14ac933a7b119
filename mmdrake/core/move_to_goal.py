"""The move-to-goal motor schema (paper 4.1) and the goal-reached test (4, step 1)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import HALT, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, wrap_angle


class MoveToGoal(LeafSystem):
    """Pulls the gripper tip toward the goal and steers the wheels toward it.

    .. pydrake_system::

        name: MoveToGoal
        input_ports:
        - position
        - gain_scale (optional)
        output_ports:
        - wrenches
        - goal_distance
        - tip_position

    `wrenches`: f = f_c * u_{g/ee} on the gripper tip (eq. 2) and a steering
    pseudo-torque k_s * angle(wheels -> line base-to-goal) (4.1); once the tip is
    within `tolerance` of the goal, `halt` and no force (4, step 1).
    `goal_distance` (1): |goal - tip| (m). `tip_position` (3): the tip, world frame.
    `gain_scale` (1), when connected, multiplies f_c: the pilot's way to
    reconfigure the schema (paper 6).
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float = 1.0,
                 steer_gain: float = 1.0, tolerance: float = 0.02):
        super().__init__()
        self._robot = robot
        self._kin = robot.kinematics
        self._goal = np.asarray(goal, dtype=float).reshape(3)
        self._gain = float(gain)
        self._steer_gain = float(steer_gain)
        self._tolerance = float(tolerance)
        self._goal_xyz = self._goal.tolist()
        self._i_x = robot.q_index["base_x"]
        self._i_y = robot.q_index["base_y"]
        self._i_steer = robot.q_index["steer"]
        self._body = bodies(robot.tip_body)
        self._p_BP = rows(robot.p_BTip)
        self._torque = rows(0.0, 0.0, 0.0)
        self._source = ("goal",)
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._scale = OptionalInput(self.DeclareVectorInputPort("gain_scale", 1))
        position = {self._position_port.ticket()}
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches,
            {self._position_port.ticket(), self._scale.port.ticket()})
        self.DeclareVectorOutputPort("goal_distance", BasicVector(1), self._calc_distance,
                                     position)
        self._tip_port = self.DeclareVectorOutputPort("tip_position", BasicVector(3),
                                                      self._calc_tip, position)

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def _calc_tip(self, context, output):
        self._kin.set(self._position_port.Eval(context))
        output.SetFromVector(
            self._robot.tip_frame.CalcPoseInWorld(self._kin.context).translation())

    def _calc_distance(self, context, output):
        tip = self._tip_port.Eval(context)
        output.SetAtIndex(0, self._error(tip.tolist())[3])

    def _error(self, tip):
        """(goal - tip, |goal - tip|) in floats: x, y, z, distance."""
        gx, gy, gz = self._goal_xyz
        ex, ey, ez = gx - tip[0], gy - tip[1], gz - tip[2]
        return ex, ey, ez, math.sqrt(ex * ex + ey * ey + ez * ez)

    def _calc_wrenches(self, context, output):
        ex, ey, ez, distance = self._error(self._tip_port.Eval(context).tolist())
        if distance <= self._tolerance:
            output.set_value(HALT)
            return
        k = self._gain * self._scale.value(context) / distance
        q = self._position_port.Eval(context).tolist()
        dx = self._goal_xyz[0] - q[self._i_x]
        dy = self._goal_xyz[1] - q[self._i_y]
        steer = 0.0
        if dx * dx + dy * dy > 1e-12:
            steer = self._steer_gain * wrap_angle(math.atan2(dy, dx) - q[self._i_steer])
        output.set_value(PseudoWrenches.of(
            self._body, self._p_BP, np.array(((k * ex, k * ey, k * ez),)), self._torque,
            self._source, steer, {"goal": steer}))
