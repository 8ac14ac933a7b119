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
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from mmdrake.core.pseudo_wrench import PseudoWrenches
from mmdrake.core.robot import RATES, RobotModel


class MoveRobot(LeafSystem):
    """The move-robot computation of figure 1.

    .. pydrake_system::

        name: MoveRobot
        input_ports:
        - position
        - damping
        - wrenches_0
        - ...
        - wrenches_{n-1}
        output_ports:
        - rates
        - pseudo_torques
        - base_pseudo_forces

    `position` (nq); `damping` (7, one c_i per rate of `RATES`); one `wrenches_i`
    per schema (n fixed when the diagram is built).
    `pseudo_torques` (7): the schemas' pseudo-torques on the commanded rates:
    steering (the summed steering pseudo-torques of 4.1, plus J^T f's share on the
    steering joint), drive (the base's pseudo-force along the wheels) and the five
    arm joints (J^T f, eq. 3). Zeros once a schema halts (4, step 1).
    `rates` (7): pseudo_torques / damping (eq. 1): steering rate (rad/s), drive
    speed along the wheels (m/s), five arm rates (rad/s); before the speed limits.
    `base_pseudo_forces` (3): J^T f on the base's x, y and steering joints, the
    pseudo-force the base is pulled with (what extensions steer the wheels onto).
    """

    def __init__(self, robot: RobotModel, num_schemas: int):
        super().__init__()
        self._robot = robot
        self._plant = robot.plant
        self._kin = robot.kinematics
        self._frames = robot.body_frames
        self._world = robot.plant.world_frame()
        self._v_base = [robot.v_index[n] for n in ("base_x", "base_y", "steer")]
        self._q_steer = robot.q_index["steer"]
        self._v_arm = robot.arm_v
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._damping_port = self.DeclareVectorInputPort("damping", len(RATES))
        self._wrench_ports = [
            self.DeclareAbstractInputPort(f"wrenches_{i}",
                                          AbstractValue.Make(PseudoWrenches()))
            for i in range(num_schemas)]
        self._torques = self.DeclareCacheEntry(
            "rate pseudo-torques and the base's generalized pseudo-forces",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                (np.zeros(len(RATES)), np.zeros(3))), calc=self._calc_torques),
            {self.all_input_ports_ticket()})
        self.DeclareVectorOutputPort(
            "rates", BasicVector(len(RATES)), self._calc_rates, {self._torques.ticket(),
                                                                 self._damping_port.ticket()})
        self.DeclareVectorOutputPort(
            "pseudo_torques", BasicVector(len(RATES)),
            lambda context, output: output.SetFromVector(self._torques.Eval(context)[0]),
            {self._torques.ticket()})
        self.DeclareVectorOutputPort(
            "base_pseudo_forces", BasicVector(3),
            lambda context, output: output.SetFromVector(self._torques.Eval(context)[1]),
            {self._torques.ticket()})

    def num_schemas(self) -> int:
        return len(self._wrench_ports)

    def generalized_pseudo_forces(self, q, wrenches: PseudoWrenches) -> np.ndarray:
        """tau = sum_k J_k^T f_k over the bundle (eq. 3), one entry per velocity."""
        return self._generalized(q, (wrenches,))

    def _generalized(self, q, bundles) -> np.ndarray:
        """tau = sum_k J_k^T f_k over every wrench of `bundles`, in their order.

        Wrenches on one body share one Jacobian call: its points' translational
        Jacobians stacked (3k x nv) and, when a torque acts, its angular Jacobian
        (the body's torques summed in floats, in order: numpy's sum over rows).
        """
        self._kin.set(q)
        tau = np.zeros(self._robot.nv)
        groups: dict[int, list] = {}
        for w in bundles:
            points, forces, torques = w.p_BP.tolist(), w.force.tolist(), w.torque.tolist()
            for k, b in enumerate(w.body.tolist()):
                g = groups.get(b)
                if g is None:
                    groups[b] = [[points[k]], forces[k], torques[k]]
                    continue
                g[0].append(points[k])
                g[1] = g[1] + forces[k]
                t, u = g[2], torques[k]
                g[2] = [t[0] + u[0], t[1] + u[1], t[2] + u[2]]
        if not groups:
            return tau
        kV = JacobianWrtVariable.kV
        context, plant, world = self._kin.context, self._plant, self._world
        for b, (points, forces, torque) in groups.items():
            frame = self._frames[b]
            p_BP = points[0] if len(points) == 1 else np.array(points).T
            Jv = plant.CalcJacobianTranslationalVelocity(context, kV, frame, p_BP,
                                                         world, world)
            tau += np.array(forces) @ Jv
            if torque[0] or torque[1] or torque[2]:
                Jw = plant.CalcJacobianAngularVelocity(context, kV, frame, world, world)
                tau += np.array(torque) @ Jw
        return tau

    def rate_pseudo_torques(self, q, wrenches: PseudoWrenches) -> np.ndarray:
        """Pseudo-torques on the 7 commanded rates: steer, drive, five arm joints."""
        return self._fold(q, (wrenches,), wrenches.steer)[0]

    def _fold(self, q, bundles, steer: float):
        """(pseudo-torques on the 7 rates, J^T f on the base's x, y, steer), the
        bundles' steering pseudo-torques summing to `steer`."""
        tau = self._generalized(q, bundles)
        bx, by, bs = tau[self._v_base].tolist()
        s = float(q[self._q_steer])
        torques = np.empty(len(RATES))
        torques[0] = bs + steer
        torques[1] = bx * math.cos(s) + by * math.sin(s)
        torques[2:] = tau[self._v_arm]
        return torques, np.array((bx, by, bs))

    def _calc_torques(self, context, value):
        live, steer = [], 0
        for port in self._wrench_ports:
            w = port.EvalAbstract(context).get_value()
            if w.halt:
                value.set_value((np.zeros(len(RATES)), np.zeros(3)))
                return
            if w.steer or w.body.size:
                live.append(w)
                steer += w.steer
        value.set_value(self._fold(self._position_port.Eval(context), live, steer))

    def _calc_rates(self, context, output):
        tau = self._torques.Eval(context)[0]
        output.SetFromVector(tau / self._damping_port.Eval(context))


class SpeedLimits(LeafSystem):
    """The joints' speed limits (paper 5.1's published speeds), applied to the
    commanded rates.

    .. pydrake_system::

        name: SpeedLimits
        input_ports:
        - rates
        output_ports:
        - rates

    The drive and arm rates are scaled together by one factor so the most
    saturated joint just meets its limit. That keeps the direction of motion that
    J^T f prescribes in joint space (4.3: joint scaling matters; clipping joints
    one by one would turn the motion toward the joints that are not saturated).
    Steering moves no point of the robot, so it is clipped on its own.
    """

    def __init__(self, robot: RobotModel):
        super().__init__()
        self._limits = robot.rate_limits.copy()
        self._steer_limit = float(self._limits[0])
        self._others = list(enumerate(self._limits[1:].tolist(), start=1))
        self._rates_port = self.DeclareVectorInputPort("rates", len(RATES))
        self.DeclareVectorOutputPort("rates", BasicVector(len(RATES)), self._calc)

    def limit(self, rates: np.ndarray) -> np.ndarray:
        """Applies the speed limits (see the class docstring)."""
        out = np.asarray(rates, dtype=float).tolist()
        limit = self._steer_limit
        out[0] = min(max(out[0], -limit), limit)
        ratio = max(abs(out[i]) / limit_i for i, limit_i in self._others)
        if ratio > 1.0:
            for i in range(1, len(out)):
                out[i] /= ratio
        return np.array(out)

    def _calc(self, context, output):
        output.SetFromVector(self.limit(self._rates_port.Eval(context)))
