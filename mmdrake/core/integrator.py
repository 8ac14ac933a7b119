"""The kinematic integrator: commanded rates to joint positions (paper 4, step 5).

The paper simulates kinematics: desired joint speeds are used directly. This
discrete system holds the plant's positions as state, updated at a fixed control
period from the commanded rates, with the synchro-drive mapping xdot = v cos(steer),
ydot = v sin(steer) (the body translates, never rotates) and the joints' speed and
position limits enforced.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from mmdrake.core.robot import RATES, RobotModel


class SynchroDriveIntegrator(LeafSystem):
    """Integrates `rates` (7) into `position` (nq) every `period` seconds.

    .. pydrake_system::

        name: SynchroDriveIntegrator
        input_ports:
        - rates
        output_ports:
        - position

    `rates` (7): steering rate, drive speed along the wheels, five arm rates.
    `position` (nq): the plant's positions (the discrete state).

    Over one period the commands are held. The steering angle then moves linearly and
    the base follows the exact arc of a constant-speed, constant-turn-rate motion
    (not an Euler step), so a straight drive stays exactly on its line. Rates are
    clipped to the joints' speed limits and positions to their position limits.
    """

    def __init__(self, robot: RobotModel, period: float = 0.01, q0=None):
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"period must be positive, got {period}")
        self._period = float(period)
        self._limits = robot.rate_limits.copy()
        self._lower = robot.q_lower.copy()
        self._upper = robot.q_upper.copy()
        self._i_x = robot.q_index["base_x"]
        self._i_y = robot.q_index["base_y"]
        self._i_steer = robot.q_index["steer"]
        self._i_arm = robot.arm_q
        # The same bounds as floats, for the step's float math.
        self._rate_bounds = [(-x, x) for x in self._limits.tolist()]
        self._q_bounds = list(zip(self._lower.tolist(), self._upper.tolist(), strict=True))
        self._arm = list(zip(self._i_arm.tolist(), range(2, len(RATES)), strict=True))
        q0 = robot.default_positions() if q0 is None else np.asarray(q0, float)
        self._state = self.DeclareDiscreteState(q0)
        self.DeclareVectorInputPort("rates", len(RATES))
        self.DeclareStateOutputPort("position", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    @property
    def period(self) -> float:
        return self._period

    def step(self, q: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """One period of integration from positions q under commanded rates."""
        h = self._period
        r = np.asarray(rates, dtype=float).tolist()
        if not all(map(math.isfinite, r)):
            raise RuntimeError(f"non-finite rate command {r}")
        r = [min(max(x, lo), hi) for x, (lo, hi) in zip(r, self._rate_bounds, strict=True)]
        w, v = r[0], r[1]
        q = np.asarray(q, dtype=float).tolist()
        s0 = q[self._i_steer]
        s1 = s0 + w * h
        if abs(w * h) > 1e-9:
            dx = v / w * (math.sin(s1) - math.sin(s0))
            dy = -v / w * (math.cos(s1) - math.cos(s0))
        else:
            mid = s0 + 0.5 * w * h
            dx, dy = v * h * math.cos(mid), v * h * math.sin(mid)
        q[self._i_x] += dx
        q[self._i_y] += dy
        q[self._i_steer] = s1
        for i, k in self._arm:
            q[i] += r[k] * h
        return np.array([min(max(x, lo), hi)
                         for x, (lo, hi) in zip(q, self._q_bounds, strict=True)])

    def _update(self, context, discrete_state):
        q = context.get_discrete_state(self._state).get_value()
        rates = self.get_input_port(0).Eval(context)
        discrete_state.set_value(self._state, self.step(q, rates))
