"""The noise motor schema (paper 2.3, Arkin 1989): a random pull on the base."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel, wrap_angle

PERSISTENCE = 1.0  # s; how long the noise keeps one direction


def gain_with_extra(gain: float, extra: OptionalInput, context) -> float:
    """`gain` plus the optional input's value, when that input is connected."""
    return gain + extra.port.Eval(context)[0] if extra.has_value(context) else gain


class Noise(LeafSystem):
    """The noise schema (paper 2.3, Arkin 1989): a random pseudo-force on the base.

    A horizontal force of magnitude `gain` whose direction is drawn afresh every
    `persistence` seconds, with a steering pseudo-torque toward it. The direction in
    window k is drawn from numpy's generator seeded with (seed, k), so a run is the
    same every time and needs no state.
    .. pydrake_system::

        name: Noise
        input_ports:
        - position
        - extra_gain (optional)
        output_ports:
        - wrenches

    `extra_gain` (1), when connected, is added to `gain` (the pilot's switch, paper 6).
    """

    def __init__(self, robot: RobotModel, *, gain: float, persistence: float = PERSISTENCE,
                 seed: int, steer_gain: float = 1.0):
        super().__init__()
        if not persistence > 0:
            raise ValueError(f"persistence must be positive, got {persistence}")
        self._gain, self._persistence = float(gain), float(persistence)
        self._seed = int(seed)
        self._steer_gain = float(steer_gain)
        self._base = bodies(robot.base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._source = ("noise",)
        self._i_steer = robot.q_index["steer"]
        self._window = -1
        self._angle = 0.0
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._extra = OptionalInput(self.DeclareVectorInputPort("extra_gain", 1), 0.0)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def direction(self, t: float) -> float:
        """The noise direction (rad) at time t."""
        window = int(t // self._persistence)
        if window != self._window:
            rng = np.random.default_rng([self._seed, window])
            self._window, self._angle = window, float(rng.uniform(-math.pi, math.pi))
        return self._angle

    def _calc(self, context, output):
        gain = gain_with_extra(self._gain, self._extra, context)
        if gain == 0.0:
            output.set_value(NO_WRENCHES)
            return
        a = self.direction(context.get_time())
        steer = self._steer_gain * wrap_angle(
            a - self._position_port.Eval(context)[self._i_steer])
        output.set_value(PseudoWrenches.of(
            self._base, self._zero_row,
            np.array(((gain * math.cos(a), gain * math.sin(a), 0.0),)), self._zero_row,
            self._source, float(steer), {"noise": steer}))
