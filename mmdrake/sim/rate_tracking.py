"""The reactive layer's side of the torque controller (paper 4, step 5: the desired
joint speeds "used as inputs to a dynamic model to compute the actual joint torques
required to produce the desired joint speeds").

Two systems around the velocity controller of mmdrake.sim.dynamics, both
updated at the control period only: the plant's positions sampled for the schemas
(`PlantSampler`) and the commanded rates held as the controller's desired state
(`RateReference`). Between control steps nothing written in Python runs.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from mmdrake.core.robot import RATES, RobotModel


class PlantSampler(LeafSystem):
    """The plant's positions, held between control steps: what the schemas read.

    .. pydrake_system::

        name: PlantSampler
        input_ports:
        - state
        output_ports:
        - position

    `state` (nq + nv): the plant's state. `position` (nq): its positions sampled
    every `period`, `lead` seconds before each control step (the discrete state,
    starting at `q0`). The control step at t = k period then computes the rates
    from the positions at t - lead: the controller's latency of one plant step,
    and the reactive layer is evaluated once per control step, as with the
    kinematic integrator.
    """

    def __init__(self, nq: int, nv: int, period: float, lead: float, q0):
        super().__init__()
        self._nq = nq
        self._state = self.DeclareDiscreteState(np.asarray(q0, dtype=float))
        self._input = self.DeclareVectorInputPort("state", nq + nv)
        self.DeclareStateOutputPort("position", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, period - lead, self._sample)

    def _sample(self, context, discrete_state):
        discrete_state.set_value(self._state, self._input.Eval(context)[:self._nq])


class RateReference(LeafSystem):
    """The commanded rates as the controller's desired state, held for a control
    period.

    .. pydrake_system::

        name: RateReference
        input_ports:
        - rates
        - position
        output_ports:
        - desired_state

    `rates` (7, RATES: steering rate, drive speed along the wheels, five arm
    rates) and `position` (nq, the sampled positions), read at every control step.
    `desired_state` (nq + nv, the discrete state, from `q0` at rest): the
    positions as given (the controller has no position gain) and the joint
    velocities the rates stand for: the synchro-drive's xdot = v cos(steer),
    ydot = v sin(steer) (the kinematic integrator's mapping), the others as given.
    """

    def __init__(self, robot: RobotModel, period: float, q0):
        super().__init__()
        self._nq, self._nv = robot.nq, robot.nv
        self._i_steer = robot.q_index["steer"]
        self._v_x, self._v_y = robot.v_index["base_x"], robot.v_index["base_y"]
        self._v_rates = np.array([robot.v_index[n] for n in RATES if n != "drive"])
        self._i_rates = np.array([i for i, n in enumerate(RATES) if n != "drive"])
        self._i_drive = RATES.index("drive")
        self._rates = self.DeclareVectorInputPort("rates", len(RATES))
        self._position = self.DeclareVectorInputPort("position", robot.nq)
        x0 = np.concatenate((np.asarray(q0, dtype=float), np.zeros(robot.nv)))
        self._state = self.DeclareDiscreteState(x0)
        self.DeclareStateOutputPort("desired_state", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)

    def velocities(self, q, rates) -> np.ndarray:
        """The joint velocities (nv) that the 7 commanded rates stand for at q."""
        v = np.zeros(self._nv)
        s = q[self._i_steer]
        drive = rates[self._i_drive]
        v[self._v_x], v[self._v_y] = drive * math.cos(s), drive * math.sin(s)
        v[self._v_rates] = np.asarray(rates)[self._i_rates]
        return v

    def _update(self, context, discrete_state):
        q = self._position.Eval(context)
        v = self.velocities(q, self._rates.Eval(context))
        discrete_state.set_value(self._state, np.concatenate((q, v)))
