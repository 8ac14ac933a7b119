"""Standoff (beyond the paper): a base too near the goal is pushed out of the arm's way."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, horizontal_reach

SLACK = 0.05  # m; the standoff radius is the arm's reach at the goal's height less this
RAMP = 0.1  # m; the push rises to its gain over this much crowding


class Standoff(LeafSystem):
    """Keeps the base at the arm's reach from the goal.

    .. pydrake_system::

        name: Standoff
        input_ports:
        - position
        output_ports:
        - wrenches

    Once the base is nearer the goal, horizontally, than r* = (the arm's reach at
    the goal's height) - SLACK, a force of `gain` * min(1, (r* - r) / RAMP)
    pushes the base straight away from it. Eq. 2 alone gives the base only the
    horizontal part of the tip's pull, nothing once the tip is over the goal, so a
    base that came too near holds the arm folded against it: for a low goal the
    wrist meets the base, for any goal the arm is crowded.
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float):
        super().__init__()
        self._goal = np.asarray(goal, dtype=float).reshape(3)
        self._gain = float(gain)
        self._radius = horizontal_reach(self._goal[2]) - SLACK
        self._body = bodies(robot.base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._source = ("standoff",)
        self._i_x = robot.q_index["base_x"]
        self._i_y = robot.q_index["base_y"]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        q = self._position_port.Eval(context)
        dx = self._goal[0] - q[self._i_x]
        dy = self._goal[1] - q[self._i_y]
        r = math.hypot(dx, dy)
        if not 1e-9 < r < self._radius:
            output.set_value(NO_WRENCHES)
            return
        push = self._gain * min(1.0, (self._radius - r) / RAMP) / r
        output.set_value(PseudoWrenches.of(
            self._body, self._zero_row, np.array(((-push * dx, -push * dy, 0.0),)),
            self._zero_row, self._source))
