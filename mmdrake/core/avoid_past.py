"""The avoid-past motor schema (paper 2.3): repulsion from where the base has been."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.noise import gain_with_extra
from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, wrap_angle

AVOID_PAST_IGNORED = 4  # samples; the most recent stored positions never repel
RADIUS = 0.6  # m; a stored position repels the base within this distance
PERIOD = 0.5  # s; how often the base's position is stored
MEMORY = 40  # samples; how many stored positions are kept


class AvoidPast(LeafSystem):
    """The avoid-past schema (paper 2.3, Balch and Arkin 1993): repulsion from where
    the base has recently been.

    Every `period` seconds the base position is stored (the last `memory` of them,
    as discrete state). Each stored position older than `ignore_recent` samples
    repels the base within `radius`, linearly from zero at the radius to `gain` at
    the point, with a steering pseudo-torque away.
    .. pydrake_system::

        name: AvoidPast
        input_ports:
        - position
        - extra_gain (optional)
        output_ports:
        - wrenches

    `extra_gain` (1), when connected, is added to `gain` (the pilot's switch, paper 6).
    """

    def __init__(self, robot: RobotModel, *, gain: float, radius: float = RADIUS,
                 period: float = PERIOD, memory: int = MEMORY,
                 ignore_recent: int = AVOID_PAST_IGNORED,
                 steer_gain: float = 1.0):
        super().__init__()
        self._gain, self._radius = float(gain), float(radius)
        self._memory, self._ignore = int(memory), int(ignore_recent)
        self._steer_gain = float(steer_gain)
        self._base = bodies(robot.base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._source = ("avoid_past",)
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        # State: `memory` positions (x, y) then the number stored so far.
        self._state = self.DeclareDiscreteState(np.zeros(2 * self._memory + 1))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._extra = OptionalInput(self.DeclareVectorInputPort("extra_gain", 1), 0.0)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._store)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _store(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        n = int(x[-1])
        points = x[:-1].reshape(self._memory, 2)
        points = np.roll(points, -1, axis=0)
        points[-1] = self._position_port.Eval(context)[self._i_xy]
        discrete_state.set_value(self._state, np.concatenate(
            (points.reshape(-1), [min(n + 1, self._memory)])))

    def _calc(self, context, output):
        gain = gain_with_extra(self._gain, self._extra, context)
        if gain == 0.0:
            output.set_value(NO_WRENCHES)
            return
        x = context.get_discrete_state(self._state).get_value()
        n = int(x[-1]) - self._ignore
        if n <= 0:
            output.set_value(NO_WRENCHES)
            return
        points = x[:-1].reshape(self._memory, 2)[-int(x[-1]):-self._ignore]
        q = self._position_port.Eval(context)
        d = q[self._i_xy] - points
        r = np.linalg.norm(d, axis=1)
        near = (r < self._radius) & (r > 1e-9)
        if not near.any():
            output.set_value(NO_WRENCHES)
            return
        f = (gain * (self._radius - r[near]) / self._radius / r[near]) @ d[near]
        steer = self._steer_gain * (np.linalg.norm(f) / gain) * wrap_angle(
            math.atan2(f[1], f[0]) - q[self._i_steer])
        output.set_value(PseudoWrenches.of(
            self._base, self._zero_row, np.array(((f[0], f[1], 0.0),)), self._zero_row,
            self._source, float(steer), {"avoid_past": steer}))
