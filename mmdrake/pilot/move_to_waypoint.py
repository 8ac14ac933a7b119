"""The move-to-waypoint schema: the pilot's way of steering the base along a
planned route (paper section 6) with the reactive layer's own means."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, wrap_angle


class MoveToWaypoint(LeafSystem):
    """Move-to-goal for the base (paper 4.1's schema, aimed at a waypoint): a
    horizontal pseudo-force of the input's gain on the base toward the waypoint,
    with a steering pseudo-torque toward it. The pilot sets the waypoint along a
    planned route (navigator) and the gain to 0 when no route is followed.

    .. pydrake_system::

        name: MoveToWaypoint
        input_ports:
        - position
        - waypoint
        output_ports:
        - wrenches

    Inputs `position` (nq) and `waypoint` (3: x, y, gain); output `wrenches`.
    """

    def __init__(self, robot: RobotModel, *, steer_gain: float = 1.0):
        super().__init__()
        self._steer_gain = float(steer_gain)
        self._base = bodies(robot.base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._source = ("waypoint",)
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._waypoint_port = self.DeclareVectorInputPort("waypoint", 3)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        wx, wy, gain = self._waypoint_port.Eval(context).tolist()
        if gain == 0.0:
            output.set_value(NO_WRENCHES)
            return
        q = self._position_port.Eval(context).tolist()
        dx, dy = wx - q[self._i_xy[0]], wy - q[self._i_xy[1]]
        r = math.hypot(dx, dy)
        if r < 1e-9:
            output.set_value(NO_WRENCHES)
            return
        steer = self._steer_gain * wrap_angle(math.atan2(dy, dx) - q[self._i_steer])
        output.set_value(PseudoWrenches.of(
            self._base, self._zero_row, np.array(((gain * dx / r, gain * dy / r, 0.0),)),
            self._zero_row, self._source, steer, {"waypoint": steer}))
