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
from mmdrake.core.robot import RATES, RobotModel, fold_line_angle

SPEED_LIMIT_MODES = ("scale", "clip")
OBSTACLE_DAMPER_MARGIN = 0.01  # m, the clearance the velocity damper keeps
STEERING_MODES = ("paper", "force")


class MoveRobot(LeafSystem):
    """The move-robot computation of figure 1.

    Inputs: `position` (nq), `damping` (7, one c_i per rate of `RATES`), and
    `wrenches_0` ... `wrenches_{n-1}`, one per schema (n fixed when the diagram is built).
    Outputs: `rates` (7): steering rate (rad/s), drive speed along the wheels (m/s)
    and five arm joint rates (rad/s), for the kinematic integrator;
    `pseudo_torques` (7): the pseudo-torques before damping, in the same order
    (after sliding; zeros once a schema halts);
    `drive_speeds` (4, m/s): where the drive's speed goes, stage by stage, each
    capped at the drive's limit: the speed the base's pseudo-force would give
    with the wheels on its line (|f| / c), with the wheels where they are
    (|f . w| / c), after the speed limits, and after the velocity damper (the
    commanded speed). The drops between them are the speed lost to a weak or
    cancelled force, to wheels off the force's line, to the speed limits and to
    the damper (the benchmark's time breakdown).

    Speed limits ("scale", the default): the drive and arm rates are scaled together
    by one factor so the most saturated joint just meets its limit. That keeps the
    direction of motion that J^T f prescribes in joint space (4.3: joint scaling
    matters; clipping joints one by one would turn the motion toward the joints
    that are not saturated). Steering moves no point of the robot, so it is clipped
    on its own. "clip" clips every rate separately.

    Steering ("paper", as published in 4.1): the schemas' steering pseudo-torques,
    each proportional to an angle error, summed. They can cancel with the wheels
    across the base's pseudo-force, where the drive gets nothing: a dead stop.
    "force" (beyond the paper): the wheels turn toward the line of the summed base
    pseudo-force (its direction or the opposite, whichever is nearer: a synchro-drive
    drives both ways), k * angle error, so steering settles only where the drive
    gets the whole force. The schemas' steering torques are then not used.

    Velocity damper (beyond the paper; off when `damper_rate` is 0): with the avoid
    schema's `proximity` connected, the drive and arm rates are scaled down, by one
    factor, so that no robot point in range approaches an obstacle, or another part
    of the robot, faster than damper_rate * (d - margin) (Faverjon and
    Tournassoud 1987), margin being `damper_margin` for obstacles and
    `self_damper_margin` between the robot's own parts (smaller: the lowest goals
    the arm reaches keep only a few millimetres between the wrist and the base).
    Pseudo-forces shape the motion; this bounds it, so the sum of schemas cannot
    carry the robot into contact (for example the synchro-drive's wheels, still
    turning, driving the base along a line that meets an obstacle).

    Sliding (beyond the paper; off when `slide_range` is 0): the base's share of the
    pseudo-force loses its component into obstacles within `slide_range`, so the
    wheels steer along the obstacle rather than into it and the damper does not
    stall the base against it.

    Steering feed-forward (beyond the paper; "force" steering only, off when
    `steer_feedforward` is 0): the wheels also turn at that fraction of the rate at
    which the force's line turns (its angle's backward difference over one
    `period`, held as discrete state). Proportional steering alone lags a turning
    force by rate * c / k, and a lagging synchro-drive drives off the line it should
    follow; the feed-forward starts the turn as the force turns.

    Commanded base (beyond the paper; with `base_command`): input `base_command`
    (3: steering rate, drive speed, on) replaces the steering rate and the drive
    speed while its third entry is not 0 (the pilot driving a planned motion of
    the base, paper section 6), before the speed limits and the damper; the arm's
    rates come from the pseudo-torques as always. The damper's factor then scales
    the steering rate too, so a slowed motion keeps to its path.
    """

    def __init__(self, robot: RobotModel, num_schemas: int, *,
                 speed_limits: str = "scale", steering: str = "paper",
                 force_steer_gain: float = 2.0, damper_rate: float = 0.0,
                 damper_margin: float = OBSTACLE_DAMPER_MARGIN,
                 self_damper_margin: float = 0.01,
                 slide_range: float = 0.0,
                 robot_geometries: dict | None = None, steer_feedforward: float = 0.0,
                 period: float = 0.01, base_command: bool = False):
        super().__init__()
        if (damper_rate > 0 or slide_range > 0) and robot_geometries is None:
            raise ValueError("the velocity damper and sliding need the robot's geometries")
        self._slide_range = float(slide_range)
        self._damper_rate = float(damper_rate)
        self._damper_margin = float(damper_margin)
        self._self_damper_margin = float(self_damper_margin)
        self._geometries = robot_geometries or {}
        if speed_limits not in SPEED_LIMIT_MODES:
            raise ValueError(f"speed_limits must be one of {SPEED_LIMIT_MODES}, "
                             f"got {speed_limits!r}")
        if steering not in STEERING_MODES:
            raise ValueError(f"steering must be one of {STEERING_MODES}, "
                             f"got {steering!r}")
        self._steer_by_force = steering == "force"
        self._force_steer_gain = float(force_steer_gain)
        self._feedforward = float(steer_feedforward)
        if self._feedforward and not self._steer_by_force:
            raise ValueError("steer_feedforward needs steering 'force'")
        if not period > 0.0:
            raise ValueError(f"period must be positive, got {period}")
        self._period = float(period)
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
        self._base_body = robot.base_body
        self._command_port = (self.DeclareVectorInputPort("base_command", 3)
                              if base_command else None)
        self._proximity_port = None
        if self._damper_rate > 0 or self._slide_range > 0:
            from mmdrake.core.schemas import Proximity
            self._proximity_port = self.DeclareAbstractInputPort(
                "proximity", AbstractValue.Make(Proximity()))
        self._torques = self.DeclareCacheEntry(
            "rate pseudo-torques, the base force's line and size",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                (np.zeros(len(RATES)), None, 0.0)), calc=self._calc_torques),
            {self.all_input_ports_ticket()})
        self._line = None
        if self._feedforward:
            # [angle of the force's line at the last control step, whether it had one]
            self._line = self.DeclareDiscreteState(2)
            self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update_line)
        self._rates = self.DeclareCacheEntry(
            "commanded rates and the drive's speed stages",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                (np.zeros(len(RATES)), np.zeros(4))), calc=self._calc_rates_and_speeds),
            {self.all_input_ports_ticket(), self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "rates", BasicVector(len(RATES)),
            lambda context, output: output.SetFromVector(self._rates.Eval(context)[0]),
            {self._rates.ticket()})
        self.DeclareVectorOutputPort(
            "drive_speeds", BasicVector(4),
            lambda context, output: output.SetFromVector(self._rates.Eval(context)[1]),
            {self._rates.ticket()})
        self.DeclareVectorOutputPort("pseudo_torques", BasicVector(len(RATES)),
                                     self._calc_pseudo_torques,
                                     {self._torques.ticket()})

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

    def _slide(self, fx: float, fy: float, prox) -> tuple[float, float]:
        """The base force without its component into obstacles the base is near,
        removed in proportion to nearness (full at the margin, none at the edge of
        the influence threshold): the base slides along an obstacle."""
        for i, d in enumerate(prox.distance):
            if self._geometries[prox.robot_id[i]].body != self._base_body:
                continue
            n = prox.n_away[i]
            norm = math.hypot(n[0], n[1])
            if norm < 1e-9:
                continue
            nx, ny = n[0] / norm, n[1] / norm
            into = fx * nx + fy * ny
            if into < 0:
                w = min(1.0, max(0.0, (self._slide_range - d)
                                 / (self._slide_range - self._damper_margin)))
                fx, fy = fx - w * into * nx, fy - w * into * ny
        return fx, fy

    def rate_pseudo_torques(self, q, wrenches: PseudoWrenches, prox=None) -> np.ndarray:
        """Pseudo-torques on the 7 commanded rates: steer, drive, five arm joints."""
        return self._rate_pseudo_torques(q, wrenches, prox)[0]

    def _rate_pseudo_torques(self, q, wrenches: PseudoWrenches, prox=None):
        """(pseudo-torques on the 7 rates, the angle of the base force's line or None,
        the base force's size)."""
        tau = self.generalized_pseudo_forces(q, wrenches)
        s = q[self._q_steer]
        fx, fy = tau[self._v_x], tau[self._v_y]
        if prox is not None and self._slide_range > 0 and len(prox):
            fx, fy = self._slide(fx, fy, prox)
        drive = fx * math.cos(s) + fy * math.sin(s)
        line = math.atan2(fy, fx) if fx or fy else None
        if self._steer_by_force:
            error = 0.0 if line is None else fold_line_angle(line - s)
            steer = tau[self._v_steer] + self._force_steer_gain * error
        else:
            steer = tau[self._v_steer] + wrenches.steer
        return (np.concatenate(([steer, drive], tau[self._v_arm])), line,
                math.hypot(fx, fy))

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
        torques = self._torques.Eval(context)
        output.SetFromVector(np.zeros(len(RATES)) if torques is None else torques[0])

    def _calc_torques(self, context, value):
        wrenches = self._summed(context)
        if wrenches.halt:
            value.set_value(None)
            return
        q = self._position_port.Eval(context)
        prox = None if self._proximity_port is None else self._proximity_port.Eval(context)
        value.set_value(self._rate_pseudo_torques(q, wrenches, prox))

    def _update_line(self, context, discrete_state):
        torques = self._torques.Eval(context)
        line = None if torques is None else torques[1]
        discrete_state.set_value(self._line, [0.0, 0.0] if line is None else [line, 1.0])

    def _calc_rates_and_speeds(self, context, value):
        torques = self._torques.Eval(context)
        if torques is None:
            value.set_value((np.zeros(len(RATES)), np.zeros(4)))
            return
        tau, line, force = torques
        q = self._position_port.Eval(context)
        c = self._damping_port.Eval(context)
        rates = tau / c
        if self._line is not None and line is not None:
            last, had = context.get_discrete_state(self._line).get_value()
            if had:
                rates[0] += self._feedforward * fold_line_angle(line - last) / self._period
        commanded = False
        if self._command_port is not None:
            command = self._command_port.Eval(context)
            if command[2]:
                commanded = True
                rates[0], rates[1] = command[0], command[1]
                force = abs(command[1]) * c[1]
        top = self._limits[1]
        speeds = [min(force / c[1], top), min(abs(rates[1]), top)]
        rates = self.limit(rates)
        speeds.append(abs(rates[1]))
        if self._proximity_port is not None and self._damper_rate > 0:
            prox = self._proximity_port.Eval(context)
            k = self.damper_scale(q, rates, prox)
            rates[1:] *= k
            if commanded:
                rates[0] *= k
        speeds.append(abs(rates[1]))
        value.set_value((rates, np.array(speeds)))

    def generalized_velocities(self, q, rates) -> np.ndarray:
        """The plant's velocities for commanded rates (synchro-drive: v along steer)."""
        v = np.zeros(self._robot.nv)
        s = q[self._q_steer]
        v[self._v_x] = rates[1] * math.cos(s)
        v[self._v_y] = rates[1] * math.sin(s)
        v[self._v_steer] = rates[0]
        v[self._v_arm] = rates[2:]
        return v

    def _point_velocities(self, points, v) -> np.ndarray:
        """World velocities (k x 3) of robot points, each (geometry id, point in the
        geometry's frame), with one Jacobian call per body."""
        out = np.empty((len(points), 3))
        groups: dict[int, tuple[list, list]] = {}
        for n, (gid, p_GC) in enumerate(points):
            info = self._geometries[gid]
            rows, p_BC = groups.setdefault(info.body, ([], []))
            rows.append(n)
            p_BC.append(info.X_BG.multiply(p_GC))
        for body, (rows, p_BC) in groups.items():
            J = self._plant.CalcJacobianTranslationalVelocity(
                self._context, JacobianWrtVariable.kV, self._frames[body],
                np.array(p_BC).T, self._world, self._world)
            out[rows] = (J @ v).reshape(-1, 3)
        return out

    def damper_scale(self, q, rates, prox) -> float:
        """The largest k in [0, 1] with d_dot(k * rates) >= -rate * (d - margin) for
        every pair in `prox`, d_dot the rate of change of its signed distance."""
        if not len(prox) and not prox.self_distance:
            return 1.0
        self._set_positions(q)
        v = self.generalized_velocities(q, rates)
        n = len(prox.distance)
        points = list(zip(prox.robot_id, prox.p_GC, strict=True))
        for (a, b), (p_A, p_B) in zip(prox.self_ids, prox.self_points,
                                          strict=True):
            points += [(a, p_A), (b, p_B)]
        velocity = self._point_velocities(points, v)
        k = 1.0
        for i, d in enumerate(prox.distance):
            closing = -(prox.n_away[i] @ velocity[i])
            if closing > 0:
                allowed = max(0.0, self._damper_rate * (d - self._damper_margin))
                k = min(k, allowed / closing)
        for i, d in enumerate(prox.self_distance):
            closing = -(prox.self_normal[i] @ (velocity[n + 2 * i]
                                                - velocity[n + 2 * i + 1]))
            if closing > 0:
                allowed = max(0.0, self._damper_rate * (d - self._self_damper_margin))
                k = min(k, allowed / closing)
        return k
