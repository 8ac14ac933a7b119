"""The avoid-static-obstacle motor schema (paper 4.2), one system for every obstacle.

Joint repulsion (spherical fields about the joints) and limb repulsion (cylindrical
fields about the limbs' axes: a force and a torque on the limb's joint), plus a
steering pseudo-torque away from obstacles. Distances and closest points come
from SceneGraph's signed-distance query.

Design choice (cost at 100 obstacles): one system serves every obstacle. One
signed-distance query with `max_distance` equal to the influence threshold
returns only the pairs in range, so obstacles out of range cost nothing; one
system per obstacle would pay the framework's per-system cost and a query each.
Every wrench is labelled with its obstacle, so each obstacle's contribution stays
separate, as the paper's independent agents.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.core.robot import RobotModel, rotate, wrap_angle


class RepulsionProfile:
    """Magnitude of a repulsive pseudo-force against signed distance d (paper 4.2).

    The paper leaves the profile within the threshold open. Kinds:
    - "linear" (default): Arkin's avoid-static-obstacle (IJRR 1989): zero beyond the
      influence threshold S, rising linearly to `gain` at the safety margin R and
      on past it, m = gain * (S - d) / (S - R). Continuous (no jump as an obstacle
      enters range, which a sampled controller would chatter on) and growing without
      bound into penetration, without the infinity of Arkin's original.
    - "inverse": Khatib-like, gain * (1/d - 1/S) / (1/R - 1/S), steeper near contact.
    - "constant": gain within S (the simplest field; jumps at S).
    """

    KINDS = ("linear", "inverse", "constant")

    def __init__(self, kind: str = "linear", *, gain: float = 3.0,
                 influence: float = 0.3, margin: float = 0.05):
        if kind not in self.KINDS:
            raise ValueError(f"unknown profile {kind!r}; use one of {self.KINDS}")
        if not influence > margin >= 0.0:
            raise ValueError(f"needs influence > margin >= 0, got influence "
                             f"{influence} and margin {margin}")
        self.kind, self.gain = kind, float(gain)
        self.influence, self.margin = float(influence), float(margin)

    def __call__(self, d: float) -> float:
        s, r = self.influence, self.margin
        if d >= s:
            return 0.0
        if self.kind == "linear":
            return self.gain * (s - d) / (s - r)
        if self.kind == "inverse":
            d_eff = max(d, 1e-3)
            return self.gain * (1.0 / d_eff - 1.0 / s) / (1.0 / max(r, 1e-3) - 1.0 / s)
        return self.gain


# Self pairs farther apart than this are dropped from Proximity: several (the elbow
# and the turret, the upper arm and the base) sit 0.1-0.3 m apart in most poses,
# and nothing acts on them there (the self-avoidance threshold is 0.03 m, the
# velocity damper allows 0.27 m/s of closing at 0.1 m).
SELF_RANGE = 0.1  # m


class Proximity:
    """Robot-obstacle and robot-self pairs within range, from one signed-distance query.

    Obstacle pairs, per pair: signed distance (m), the robot geometry's id and part
    name, the obstacle's id and name, the closest point on the robot in its geometry
    frame, and the unit normal pointing away from the obstacle (world frame).
    Self pairs (the robot's own non-adjacent pairs the model allows, see
    robot.SELF_PAIRS): distance, both ids and names, both closest points, and the
    normal pointing from B to A; only those closer than SELF_RANGE.
    The ids' integer values (`robot_keys`, `obstacle_keys`, `self_keys`) and the
    robot geometries' rotations (`rotation`) are read once and shared by every
    system that reads the pairs: each read is a call into C++.
    """

    __slots__ = ("distance", "robot_id", "part", "obstacle_id", "obstacle", "p_GC",
                 "n_away", "self_distance", "self_ids", "self_parts", "self_points",
                 "self_normal", "_repulsion", "_robot_keys", "_obstacle_keys",
                 "_self_keys", "_rotations")

    def __init__(self):
        self.distance: list[float] = []
        self.robot_id: list = []
        self.part: list[str] = []
        self.obstacle_id: list = []
        self.obstacle: list[str] = []
        self.p_GC: list[np.ndarray] = []
        self.n_away: list[np.ndarray] = []
        self.self_distance: list[float] = []
        self.self_ids: list[tuple] = []
        self.self_parts: list[tuple[str, str]] = []
        self.self_points: list[tuple[np.ndarray, np.ndarray]] = []
        self.self_normal: list[np.ndarray] = []
        self._repulsion = None
        self._robot_keys = self._obstacle_keys = self._self_keys = None
        self._rotations: dict = {}

    def robot_keys(self) -> list[int]:
        """The robot geometries' id values, pair by pair."""
        if self._robot_keys is None:
            self._robot_keys = [g.get_value() for g in self.robot_id]
        return self._robot_keys

    def obstacle_keys(self) -> list[int]:
        """The obstacles' id values, pair by pair."""
        if self._obstacle_keys is None:
            self._obstacle_keys = [g.get_value() for g in self.obstacle_id]
        return self._obstacle_keys

    def self_keys(self) -> list[tuple[int, int]]:
        """Both geometries' id values, self pair by self pair."""
        if self._self_keys is None:
            self._self_keys = [(a.get_value(), b.get_value()) for a, b in self.self_ids]
        return self._self_keys

    def rotation(self, query, gid, key: int):
        """R_WG of the robot geometry `gid` (id value `key`) in `query`, the query
        the pairs come from (read once per geometry)."""
        R = self._rotations.get(key)
        if R is None:
            R = self._rotations[key] = query.GetPoseInWorld(gid).rotation()
        return R

    def horizontal_repulsion(self, profile: RepulsionProfile) -> np.ndarray:
        """The horizontal sum of `profile`'s forces over the obstacle pairs (read-only,
        computed once per Proximity and profile)."""
        cached = self._repulsion
        if cached is not None and cached[0] is profile:
            return cached[1]
        rx = ry = 0.0
        for distance, n in zip(self.distance, self.n_away, strict=True):
            m = profile(distance)
            nx, ny = n[:2].tolist()
            rx += m * nx
            ry += m * ny
        R = np.array((rx, ry))
        R.flags.writeable = False
        self._repulsion = (profile, R)
        return R

    def __deepcopy__(self, memo) -> Proximity:
        """Itself: read-only, as every value a port holds (a context's Clone)."""
        return self

    def __len__(self) -> int:
        return len(self.distance)

    def closest(self) -> tuple[float, str, str] | None:
        """(distance, robot part, obstacle) of the closest obstacle pair, or None."""
        if not self.distance:
            return None
        k = int(np.argmin(self.distance))
        return self.distance[k], self.part[k], self.obstacle[k]


ZERO = np.zeros(3)
ZERO.flags.writeable = False


def cross(a, b) -> np.ndarray:
    """a x b for 3-vectors, without numpy.cross's per-call overhead."""
    a0, a1, a2 = a.tolist() if isinstance(a, np.ndarray) else a
    b0, b1, b2 = b.tolist() if isinstance(b, np.ndarray) else b
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def limb_wrench(R_WG, info, p_GC, f, out):
    """Appends to `out` (body, p_BP, force, torque lists) the pseudo-force f at
    point p_GC of a limb's geometry (rotated R_WG in the world), moved to the
    limb's joint (its body origin): the force and the torque it makes there
    (paper 4.2's limb repulsion)."""
    out[0].append(info.body)
    out[1].append(ZERO)
    out[2].append(f)
    out[3].append(cross(rotate(R_WG, p_GC - info.p_GBo), f))


class AvoidStaticObstacles(LeafSystem):
    """Repels every joint and limb from every obstacle within the threshold.

    .. pydrake_system::

        name: AvoidStaticObstacles
        input_ports:
        - query
        - position
        - repulsion_scale (optional)
        - sensed_proximity (optional)
        output_ports:
        - proximity
        - wrenches
        - clearance

    `proximity` (Proximity): the pairs in range, robot-obstacle and robot-self,
    from one signed-distance query with `max_distance` = the threshold.
    `wrenches`: for each robot-obstacle pair closer than the threshold:
    - joint repulsion: a geometry named `joint_*` is a spherical field about a
      joint; the force pushes the joint straight away from the obstacle, at it;
    - limb repulsion: a geometry named `limb_*` is a cylindrical field about the
      limb's axis; the force pushes its closest point away, applied as a force
      and a torque on the limb's joint (the body origin);
    - steering: for pairs with the base, a pseudo-torque turning the wheels
      toward the direction away from the obstacle, weighted by the profile.
    `clearance` (1): the smallest robot-obstacle signed distance in range, or the
    threshold when nothing is in range.
    `repulsion_scale` (1), when connected, multiplies every field: the pilot's
    final approach (paper 6).
    `sensed_proximity` (Proximity), when connected, stands in for the query's
    pairs: the pairs from a sensed obstacle map (issue 21, mmdrake.perception),
    whose obstacle ids are among `obstacle_names`.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict,
                 obstacle_names: dict, *, profile: RepulsionProfile,
                 steer_gain: float = 1.0):
        super().__init__()
        self._profile = profile
        self._steer_gain = float(steer_gain)
        self._i_steer = robot.q_index["steer"]
        # Keyed by the geometries' integer ids: a dict look-up of a GeometryId
        # object costs a call into C++ for its hash.
        self._infos = {gid.get_value(): info for gid, info in robot_geometries.items()}
        self._part_keys = {gid.get_value(): info.name
                           for gid, info in robot_geometries.items()}
        self._obstacle_keys = {gid.get_value(): name
                               for gid, name in obstacle_names.items()}
        self._source_keys = {gid.get_value(): f"obstacle:{name}"
                             for gid, name in obstacle_names.items()}
        self._base_body = robot.base_body
        self._query_port = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._repulsion = OptionalInput(self.DeclareVectorInputPort("repulsion_scale", 1))
        self._sensed = OptionalInput(self.DeclareAbstractInputPort(
            "sensed_proximity", AbstractValue.Make(Proximity())))
        self._proximity_port = self.DeclareAbstractOutputPort(
            "proximity", lambda: AbstractValue.Make(Proximity()), self._calc_proximity,
            {self._query_port.ticket(), self._sensed.port.ticket()})
        proximity = self._proximity_port.cache_entry().ticket()
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches,
            {proximity, self._query_port.ticket(), self._position_port.ticket(),
             self._repulsion.port.ticket()})
        self.DeclareVectorOutputPort("clearance", BasicVector(1), self._calc_clearance,
                                     {proximity})

    @property
    def influence(self) -> float:
        return self._profile.influence

    @property
    def profile(self) -> RepulsionProfile:
        return self._profile

    def _calc_proximity(self, context, output):
        if self._sensed.connected:
            output.set_value(self._sensed.port.Eval(context))
            return
        query = self._query_port.EvalAbstract(context).get_value()
        prox = Proximity()
        robot_keys, obstacle_keys, self_keys = [], [], []
        obstacles, parts = self._obstacle_keys, self._part_keys
        influence = self._profile.influence
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(influence):
            nhat = pair.nhat_BA_W
            n0, n1, n2 = nhat.tolist()
            if not math.isfinite(n0 + n1 + n2):
                continue  # touching exactly: SceneGraph has no normal (dynamic mode)
            a, b = pair.id_A, pair.id_B
            key_a, key_b = a.get_value(), b.get_value()
            part_a, part_b = parts.get(key_a), parts.get(key_b)
            if part_a is None:
                obstacle = obstacles.get(key_a)
                if part_b is None or obstacle is None:
                    continue
                robot_id, obstacle_id, part, keys = b, a, part_b, (key_b, key_a)
                p_GC, n = pair.p_BCb, -nhat
            elif part_b is None:
                obstacle = obstacles.get(key_b)
                if obstacle is None:
                    continue
                robot_id, obstacle_id, part, keys = a, b, part_a, (key_a, key_b)
                p_GC, n = pair.p_ACa, nhat
            else:
                distance = pair.distance
                if distance >= SELF_RANGE:
                    continue
                prox.self_distance.append(distance)
                prox.self_ids.append((a, b))
                self_keys.append((key_a, key_b))
                prox.self_parts.append((part_a, part_b))
                prox.self_points.append((pair.p_ACa, pair.p_BCb))
                prox.self_normal.append(nhat)
                continue
            distance = pair.distance
            if distance >= influence:
                continue
            prox.distance.append(distance)
            prox.robot_id.append(robot_id)
            prox.part.append(part)
            prox.obstacle_id.append(obstacle_id)
            prox.obstacle.append(obstacle)
            prox.p_GC.append(p_GC)
            prox.n_away.append(n)
            robot_keys.append(keys[0])
            obstacle_keys.append(keys[1])
        prox._robot_keys, prox._obstacle_keys = robot_keys, obstacle_keys
        prox._self_keys = self_keys
        output.set_value(prox)

    def _calc_clearance(self, context, output):
        prox = self._proximity_port.EvalAbstract(context).get_value()
        output.SetAtIndex(0, min(prox.distance, default=self._profile.influence))

    def _calc_wrenches(self, context, output):
        prox = self._proximity_port.EvalAbstract(context).get_value()
        if not prox.distance:
            output.set_value(NO_WRENCHES)
            return
        scale = self._repulsion.value(context)
        query = steer_angle = None
        body, p_BP, force, torque, source = [], [], [], [], []
        rows = (body, p_BP, force, torque)
        steer_by_source: dict[str, float] = {}
        profile, infos, sources = self._profile, self._infos, self._source_keys
        robot_keys, obstacle_keys = prox.robot_keys(), prox.obstacle_keys()
        for k, distance in enumerate(prox.distance):
            robot_key = robot_keys[k]
            info = infos[robot_key]
            magnitude = profile(distance) * scale
            if magnitude == 0.0:
                continue
            nx, ny, nz = prox.n_away[k].tolist()
            f = (magnitude * nx, magnitude * ny, magnitude * nz)
            key = sources[obstacle_keys[k]]
            source.append(key)
            if info.kind == "joint":
                body.append(info.body)
                p_BP.append(info.p_BG)
                force.append(f)
                torque.append(ZERO)
            else:
                if query is None:
                    query = self._query_port.EvalAbstract(context).get_value()
                R_WG = prox.rotation(query, prox.robot_id[k], robot_key)
                limb_wrench(R_WG, info, prox.p_GC[k], f, rows)
            if info.body == self._base_body and (nx or ny):
                if steer_angle is None:
                    steer_angle = self._position_port.Eval(context)[self._i_steer]
                away = math.atan2(ny, nx)
                s = (self._steer_gain * magnitude / profile.gain
                     * wrap_angle(away - steer_angle))
                steer_by_source[key] = steer_by_source.get(key, 0.0) + s
        if not body:
            output.set_value(PseudoWrenches(steer=sum(steer_by_source.values()),
                                            steer_by_source=steer_by_source))
            return
        output.set_value(PseudoWrenches.of(
            np.array(body, dtype=np.int64), np.array(p_BP), np.array(force),
            np.array(torque), source, float(sum(steer_by_source.values())),
            steer_by_source))
