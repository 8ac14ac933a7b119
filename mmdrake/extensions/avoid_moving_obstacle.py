"""Avoid-moving-obstacle (beyond the paper; issue 21): repulsion by time to contact.

The paper's avoid-static-obstacle schema (4.2) repels by distance alone: a person
walking at the robot is repelled no more than one walking away, and only within
the threshold, too late for a base that must turn its wheels before it drives.
This schema repels what approaches, the more the sooner it would touch: for each
pair of a robot shape and a moving obstacle, the obstacle's approach speed along
the pair's normal u = n . v (n from the obstacle toward the robot), its time to
contact tau = (d - margin) / u, and a pull on the base of
gain * (1 - tau / horizon) for tau < horizon (none for what recedes). The push
leaves the obstacle's way: along n with its part along the obstacle's heading
mostly taken out, so a robot before a person's path waits, and one past its
middle hurries on across. Avoid-static-obstacle still repels a moving obstacle
by distance as any shape (its query sees it where it is): this schema adds the
approach to it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches, bodies, rows
from mmdrake.core.robot import RobotModel

GAIN = 2.0  # pseudo-force: the push at contact (move-to-goal pulls with 1)
HORIZON = 3.0  # s: times to contact beyond this do not repel
MARGIN = 0.05  # m: the clearance the time to contact counts to
RANGE = 2.0  # m: the query's reach (an obstacle farther than this is not seen)
ALONG = 0.2  # (factor): the part of the push along the obstacle's heading kept
MIN_APPROACH = 0.02  # m/s: slower approaches do not repel


class AvoidMovingObstacle(LeafSystem):
    """Pushes the base out of the way of approaching moving obstacles.

    .. pydrake_system::

        name: AvoidMovingObstacle
        input_ports:
        - query
        - obstacle_velocities
        output_ports:
        - wrenches
        - threat

    `query` (QueryObject) gives the pairs of a robot shape and a moving obstacle
    within RANGE; `obstacle_velocities` (3 n) the obstacles' velocities (m/s),
    `index` mapping each moving obstacle's geometry id to its place. `wrenches`:
    one pseudo-force on the base at its origin, labelled `moving:<name>` per
    obstacle, the sum of the pairs' pushes (the module docstring). `threat` (1):
    the largest 1 - tau / horizon over the pairs, 0 when nothing approaches
    within the horizon (the pilot's cue to hand the base back to the schemas).
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict, index: dict,
                 names: dict, *, gain: float, horizon: float = HORIZON,
                 margin: float = MARGIN, reach: float = RANGE):
        super().__init__()
        self._gain, self._horizon = float(gain), float(horizon)
        self._margin, self._reach = float(margin), float(reach)
        self._robot_keys = {gid.get_value() for gid in robot_geometries}
        self._index = {gid.get_value(): i for gid, i in index.items()}
        self._sources = {gid.get_value(): f"moving:{names[gid]}" for gid in index}
        self._body = bodies(robot.base_body)
        self._zero_row = rows(0.0, 0.0, 0.0)
        self._query_port = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._velocity_port = self.DeclareVectorInputPort("obstacle_velocities",
                                                          3 * len(index))
        self._pushes = self.DeclareCacheEntry(
            "each approaching obstacle's push, and the threat",
            ValueProducer(allocate=lambda: AbstractValue.Make(((), 0.0)),
                          calc=self._calc_pushes),
            {self._query_port.ticket(), self._velocity_port.ticket()})
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches,
            {self._pushes.ticket()})
        self.DeclareVectorOutputPort("threat", BasicVector(1), self._calc_threat,
                                     {self._pushes.ticket()})

    def push(self, distance: float, n_away, velocity) -> tuple[float, np.ndarray]:
        """(threat in [0, 1], horizontal push) of one pair: its signed distance,
        its unit normal from the obstacle toward the robot and the obstacle's
        velocity."""
        nx, ny = float(n_away[0]), float(n_away[1])
        vx, vy = float(velocity[0]), float(velocity[1])
        approach = nx * vx + ny * vy + float(n_away[2]) * float(velocity[2])
        if approach <= MIN_APPROACH:
            return 0.0, np.zeros(2)
        tau = max(distance - self._margin, 0.0) / approach
        threat = 1.0 - tau / self._horizon
        if threat <= 0.0:
            return 0.0, np.zeros(2)
        speed = math.hypot(vx, vy)
        along = (nx * vx + ny * vy) / speed if speed > 0 else 0.0
        hx = vx / speed if speed > 0 else 0.0
        hy = vy / speed if speed > 0 else 0.0
        dx = nx - (1.0 - ALONG) * along * hx
        dy = ny - (1.0 - ALONG) * along * hy
        norm = math.hypot(dx, dy)
        if norm < 1e-9:
            return threat, np.zeros(2)
        return threat, self._gain * threat * np.array([dx / norm, dy / norm])

    def _calc_pushes(self, context, cache):
        query = self._query_port.EvalAbstract(context).get_value()
        velocities = self._velocity_port.Eval(context)
        robot, index = self._robot_keys, self._index
        by_source: dict[str, np.ndarray] = {}
        worst = 0.0
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(self._reach):
            a, b = pair.id_A.get_value(), pair.id_B.get_value()
            if a in robot and b in index:
                obstacle, n = b, pair.nhat_BA_W
            elif b in robot and a in index:
                obstacle, n = a, -pair.nhat_BA_W
            else:
                continue
            if not np.isfinite(n).all():
                continue
            i = index[obstacle]
            threat, f = self.push(pair.distance, n, velocities[3 * i:3 * i + 3])
            if threat <= 0.0:
                continue
            worst = max(worst, threat)
            key = self._sources[obstacle]
            # The obstacle's strongest pair speaks for it.
            if key not in by_source or np.linalg.norm(f) > np.linalg.norm(by_source[key]):
                by_source[key] = f
        cache.set_value((tuple(by_source.items()), worst))

    def _calc_wrenches(self, context, output):
        pushes, _ = self._pushes.Eval(context)
        if not pushes:
            output.set_value(NO_WRENCHES)
            return
        n = len(pushes)
        force = np.array([(f[0], f[1], 0.0) for _, f in pushes])
        output.set_value(PseudoWrenches.of(
            np.repeat(self._body, n), np.zeros((n, 3)), force, np.zeros((n, 3)),
            [key for key, _ in pushes]))

    def _calc_threat(self, context, output):
        output.SetAtIndex(0, self._pushes.Eval(context)[1])
