"""The velocity damper (beyond the paper; Faverjon and Tournassoud 1987).

Pseudo-forces shape the motion; this bounds it, so the sum of schemas cannot carry
the robot into contact (for example the synchro-drive's wheels, still turning,
driving the base along a line that meets an obstacle).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.avoid_static_obstacle import Proximity
from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.robot import RATES, RobotModel, transform_point

OBSTACLE_MARGIN = 0.01  # m; the clearance the damper keeps from obstacles
SELF_MARGIN = 0.003  # m; the clearance it keeps between the robot's own parts


class VelocityDamper(LeafSystem):
    """Scales the commanded rates down so nothing closes on an obstacle too fast.

    .. pydrake_system::

        name: VelocityDamper
        input_ports:
        - position
        - rates
        - proximity
        - base_command (optional)
        - obstacle_velocities (optional)
        output_ports:
        - rates

    The drive and arm rates are scaled by one factor k in [0, 1], the largest with
    which no robot point in range approaches an obstacle faster than
    rate * (d - OBSTACLE_MARGIN), nor another part of the robot faster than
    rate * (d - SELF_MARGIN) (smaller: the lowest goals the arm reaches keep only
    a few millimetres between the wrist and the base). While `base_command` is on
    (its third entry not 0: the pilot driving a planned motion), the steering
    rate is scaled too, so a slowed motion keeps to its path.

    With moving obstacles (`moving_index`: a moving obstacle's geometry id to its
    place in `obstacle_velocities`, 3 n, m/s), a pair's closing speed is the
    relative one along its normal: the robot point's plus the obstacle's
    approach. Only the robot's part is scaled: a robot point closing on an
    obstacle that approaches faster than allowed is stopped (k = 0), one moving
    away is not held back.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict, *, rate: float,
                 margin: float = OBSTACLE_MARGIN, self_margin: float = SELF_MARGIN,
                 moving_index: dict | None = None):
        super().__init__()
        self._moving = {gid.get_value(): i for gid, i in (moving_index or {}).items()}
        self._rate = float(rate)
        self._margin, self._self_margin = float(margin), float(self_margin)
        self._geometries = {gid.get_value(): info for gid, info in robot_geometries.items()}
        self._robot = robot
        self._plant = robot.plant
        self._kin = robot.kinematics
        self._frames = robot.body_frames
        self._world = robot.plant.world_frame()
        self._v_x = robot.v_index["base_x"]
        self._v_y = robot.v_index["base_y"]
        self._v_steer = robot.v_index["steer"]
        self._q_steer = robot.q_index["steer"]
        self._v_arm = robot.arm_v
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._rates_port = self.DeclareVectorInputPort("rates", len(RATES))
        self._proximity_port = self.DeclareAbstractInputPort(
            "proximity", AbstractValue.Make(Proximity()))
        self._command = OptionalInput(self.DeclareVectorInputPort("base_command", 3))
        self._velocities = OptionalInput(self.DeclareVectorInputPort(
            "obstacle_velocities", 3 * len(self._moving)))
        self.DeclareVectorOutputPort("rates", BasicVector(len(RATES)), self._calc)

    def generalized_velocities(self, q, rates) -> np.ndarray:
        """The plant's velocities for commanded rates (synchro-drive: v along steer)."""
        v = np.zeros(self._robot.nv)
        s = q[self._q_steer]
        v[self._v_x] = rates[1] * math.cos(s)
        v[self._v_y] = rates[1] * math.sin(s)
        v[self._v_steer] = rates[0]
        v[self._v_arm] = rates[2:]
        return v

    def _point_velocities(self, points, v) -> list[list[float]]:
        """World velocities (3 floats each) of robot points, each (geometry id
        value, point in the geometry's frame), with one Jacobian call per body."""
        groups: dict[int, tuple[list, list]] = {}
        geometries = self._geometries
        for n, (key, p_GC) in enumerate(points):
            info = geometries[key]
            group = groups.get(info.body)
            if group is None:
                group = groups[info.body] = ([], [])
            group[0].append(n)
            group[1].append(transform_point(info.X_BG, p_GC))
        out = [None] * len(points)
        for body, (rows, p_BC) in groups.items():
            J = self._plant.CalcJacobianTranslationalVelocity(
                self._kin.context, JacobianWrtVariable.kV, self._frames[body],
                np.array(p_BC).T, self._world, self._world)
            velocities = (J @ v).tolist()
            for j, n in enumerate(rows):
                out[n] = velocities[3 * j:3 * j + 3]
        return out

    def scale(self, q, rates, prox: Proximity, obstacle_velocities=None) -> float:
        """The largest k in [0, 1] with d_dot(k * rates) >= -rate * (d - margin) for
        every pair in `prox`, d_dot the rate of change of its signed distance
        (with `obstacle_velocities`, the moving obstacles' part in it fixed)."""
        if not len(prox) and not prox.self_distance:
            return 1.0
        self._kin.set(q)
        v = self.generalized_velocities(q, rates)
        n = len(prox.distance)
        points = list(zip(prox.robot_keys(), prox.p_GC, strict=True))
        for (a, b), (p_A, p_B) in zip(prox.self_keys(), prox.self_points, strict=True):
            points += [(a, p_A), (b, p_B)]
        velocity = self._point_velocities(points, v)
        k = 1.0
        for i, d in enumerate(prox.distance):
            nx, ny, nz = prox.n_away[i].tolist()
            vx, vy, vz = velocity[i]
            closing = -(nx * vx + ny * vy + nz * vz)
            if closing > 0:
                allowed = max(0.0, self._rate * (d - self._margin))
                if obstacle_velocities is not None:
                    allowed = max(0.0, allowed - self._approach(
                        prox.obstacle_keys()[i], prox.n_away[i], obstacle_velocities))
                k = min(k, allowed / closing)
        for i, d in enumerate(prox.self_distance):
            nx, ny, nz = prox.self_normal[i].tolist()
            (ax, ay, az), (bx, by, bz) = velocity[n + 2 * i], velocity[n + 2 * i + 1]
            closing = -(nx * (ax - bx) + ny * (ay - by) + nz * (az - bz))
            if closing > 0:
                allowed = max(0.0, self._rate * (d - self._self_margin))
                k = min(k, allowed / closing)
        return k

    def _approach(self, obstacle_key: int, n_away, velocities) -> float:
        """A moving obstacle's (id value `obstacle_key`) speed toward the robot
        along the pair's normal (0 for a static one)."""
        i = self._moving.get(obstacle_key)
        if i is None:
            return 0.0
        return float(np.dot(n_away, velocities[3 * i:3 * i + 3]))

    def _calc(self, context, output):
        rates = self._rates_port.Eval(context)
        prox = self._proximity_port.EvalAbstract(context).get_value()
        if not prox.distance and not prox.self_distance:
            output.SetFromVector(rates)  # k = 1
            return
        velocities = (self._velocities.port.Eval(context)
                      if self._velocities.has_value(context) else None)
        k = self.scale(self._position_port.Eval(context), rates, prox, velocities)
        rates[1:] *= k
        if self._command.has_value(context) and self._command.port.Eval(context)[2]:
            rates[0] *= k
        output.SetFromVector(rates)
