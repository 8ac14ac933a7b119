"""MoveRobot (paper 4, steps 3-4; 4.3): pseudo-wrenches to commanded joint speeds.

Sums every schema's pseudo-wrenches linearly (4.2), maps each to joint pseudo-torques
through the Jacobian of its point, tau = J^T f (eq. 3), folds the base's share onto
the synchro-drive (drive pseudo-torque along the wheels; steering pseudo-torques
summed, 4.1) and divides by the artificial damping, qdot_i = tau_i / c_i (eq. 1).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.pseudo_wrench import PseudoWrenches
from mmdrake.robot import RATES, RobotModel

SPEED_LIMIT_MODES = ("scale", "clip")


class MoveRobot(LeafSystem):
    """The move-robot computation of figure 1.

    Inputs: `position` (nq), `damping` (7, one c_i per rate of `RATES`), and
    `wrenches_0` ... `wrenches_{n-1}`, one per schema (n fixed when the diagram is built).
    Outputs: `rates` (7): steering rate (rad/s), drive speed along the wheels (m/s)
    and five arm joint rates (rad/s), for the kinematic integrator;
    `pseudo_torques` (7): the pseudo-torques before damping, in the same order.

    Speed limits ("scale", the default): the drive and arm rates are scaled together
    by one factor so the most saturated joint just meets its limit. That keeps the
    direction of motion that J^T f prescribes in joint space (4.3: joint scaling
    matters; clipping joints one by one would turn the motion toward the joints
    that are not saturated). Steering moves no point of the robot, so it is clipped
    on its own. "clip" clips every rate separately.
    """

    def __init__(self, robot: RobotModel, num_schemas: int, *,
                 speed_limits: str = "scale"):
        super().__init__()
        if speed_limits not in SPEED_LIMIT_MODES:
            raise ValueError(f"speed_limits must be one of {SPEED_LIMIT_MODES}, "
                             f"got {speed_limits!r}")
        self._robot = robot
        self._plant = robot.plant
        self._context = robot.plant.CreateDefaultContext()
        self._q = None
        self._mode = speed_limits
        self._limits = robot.rate_limits.copy()
        self._frames = {int(i): robot.plant.get_body(i).body_frame()
                        for i in robot.plant.GetBodyIndices(robot.instance)}
        self._world = robot.plant.world_frame()
        self._v_x = robot.v_index["base_x"]
        self._v_y = robot.v_index["base_y"]
        self._v_steer = robot.v_index["steer"]
        self._q_steer = robot.q_index["steer"]
        self._v_arm = robot.arm_v
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._damping_port = self.DeclareVectorInputPort("damping", len(RATES))
        self._wrench_ports = [
            self.DeclareAbstractInputPort(f"wrenches_{i}",
                                          AbstractValue.Make(PseudoWrenches()))
            for i in range(num_schemas)]
        self.DeclareVectorOutputPort("rates", BasicVector(len(RATES)), self._calc_rates)
        self.DeclareVectorOutputPort("pseudo_torques", BasicVector(len(RATES)),
                                     self._calc_pseudo_torques)

    def num_schemas(self) -> int:
        return len(self._wrench_ports)

    def _set_positions(self, q):
        if self._q is None or not np.array_equal(q, self._q):
            self._q = np.array(q, copy=True)
            self._plant.SetPositions(self._context, self._q)

    def generalized_pseudo_forces(self, q, wrenches: PseudoWrenches) -> np.ndarray:
        """tau = sum_k J_k^T f_k over the bundle (eq. 3), one entry per velocity.

        Wrenches on one body share one Jacobian call: its points' translational
        Jacobians stacked (3k x nv) and, when a torque acts, its angular Jacobian.
        """
        self._set_positions(q)
        tau = np.zeros(self._robot.nv)
        if len(wrenches) == 0:
            return tau
        groups: dict[int, list[int]] = {}
        for k, b in enumerate(wrenches.body.tolist()):
            groups.setdefault(b, []).append(k)
        kV = JacobianWrtVariable.kV
        for b, rows in groups.items():
            frame = self._frames[b]
            Jv = self._plant.CalcJacobianTranslationalVelocity(
                self._context, kV, frame, wrenches.p_BP[rows].T, self._world,
                self._world)
            tau += wrenches.force[rows].reshape(-1) @ Jv
            torque = wrenches.torque[rows].sum(axis=0)
            if torque.any():
                Jw = self._plant.CalcJacobianAngularVelocity(
                    self._context, kV, frame, self._world, self._world)
                tau += torque @ Jw
        return tau

    def rate_pseudo_torques(self, q, wrenches: PseudoWrenches) -> np.ndarray:
        """Pseudo-torques on the 7 commanded rates: steer, drive, five arm joints."""
        tau = self.generalized_pseudo_forces(q, wrenches)
        s = q[self._q_steer]
        drive = tau[self._v_x] * math.cos(s) + tau[self._v_y] * math.sin(s)
        steer = tau[self._v_steer] + wrenches.steer
        return np.concatenate(([steer, drive], tau[self._v_arm]))

    def limit(self, rates: np.ndarray) -> np.ndarray:
        """Applies the speed limits (see the class docstring)."""
        out = np.array(rates, dtype=float)
        out[0] = min(max(out[0], -self._limits[0]), self._limits[0])
        if self._mode == "clip":
            return np.clip(out, -self._limits, self._limits)
        ratio = np.max(np.abs(out[1:]) / self._limits[1:])
        if ratio > 1.0:
            out[1:] /= ratio
        return out

    def _summed(self, context) -> PseudoWrenches:
        return PseudoWrenches.concatenate([p.Eval(context) for p in self._wrench_ports])

    def _calc_pseudo_torques(self, context, output):
        q = self._position_port.Eval(context)
        output.SetFromVector(self.rate_pseudo_torques(q, self._summed(context)))

    def _calc_rates(self, context, output):
        wrenches = self._summed(context)
        if wrenches.halt:
            output.SetFromVector(np.zeros(len(RATES)))
            return
        q = self._position_port.Eval(context)
        damping = self._damping_port.Eval(context)
        rates = self.rate_pseudo_torques(q, wrenches) / damping
        output.SetFromVector(self.limit(rates))
