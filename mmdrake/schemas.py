"""Motor schemas (paper 2.3, 4.1, 4.2), each a Drake LeafSystem with a pseudo-wrench output.

- `MoveToGoal`: a constant-magnitude pseudo-force on the end effector toward the goal
  (eq. 2), a steering pseudo-torque proportional to the angle between the wheels and
  the line from the base to the goal (4.1), and the goal-reached test (4, step 1).
- `AvoidStaticObstacles`: joint repulsion (spherical fields about the joints) and
  limb repulsion (cylindrical fields about the limbs' axes: a force and a torque on
  the limb's joint), plus a steering pseudo-torque away from obstacles (4.2).
  Distances and closest points come from SceneGraph's signed-distance query.

Design choice (cost at 100 obstacles): one AvoidStaticObstacles system serves every
obstacle. One signed-distance query with `max_distance` equal to the influence
threshold returns only the pairs in range, so obstacles out of range cost nothing;
one system per obstacle would pay the framework's per-system cost and a query each.
Every wrench is labelled with its obstacle, so each obstacle's contribution stays
separate, as the paper's independent agents.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.pseudo_wrench import PseudoWrenches
from mmdrake.robot import RobotModel


def wrap_angle(a: float) -> float:
    """The angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class _RobotKinematics:
    """A private plant context that is re-posed only when the positions change."""

    def __init__(self, robot: RobotModel):
        self.plant = robot.plant
        self.context = robot.plant.CreateDefaultContext()
        self._q = None

    def set(self, q: np.ndarray):
        if self._q is None or not np.array_equal(q, self._q):
            self._q = np.array(q, copy=True)
            self.plant.SetPositions(self.context, self._q)


class MoveToGoal(LeafSystem):
    """The move-to-goal schema (paper 4.1).

    Input  `position` (nq): the plant's positions.
    Output `wrenches`: f = f_c * u_{g/ee} on the gripper tip (eq. 2) and a steering
           pseudo-torque k_s * angle(wheels -> line base-to-goal); `halt` is set once
           the tip is within `tolerance` of the goal (4, step 1), and then no force.
    Output `goal_distance` (1): |goal - tip| (m).
    Output `tip_position` (3): the tip in the world frame.
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float = 1.0,
                 steer_gain: float = 1.0, tolerance: float = 0.02):
        super().__init__()
        self._robot = robot
        self._kin = _RobotKinematics(robot)
        self._goal = np.asarray(goal, dtype=float).reshape(3)
        self._gain = float(gain)
        self._steer_gain = float(steer_gain)
        self._tolerance = float(tolerance)
        self._i_x = robot.q_index["base_x"]
        self._i_y = robot.q_index["base_y"]
        self._i_steer = robot.q_index["steer"]
        self._body = np.array([robot.tip_body])
        self._p_BP = robot.p_BTip.reshape(1, 3)
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches)
        self.DeclareVectorOutputPort("goal_distance", BasicVector(1), self._calc_distance)
        self._tip_port = self.DeclareVectorOutputPort("tip_position", BasicVector(3),
                                                      self._calc_tip)

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def _calc_tip(self, context, output):
        self._kin.set(self._position_port.Eval(context))
        output.SetFromVector(
            self._robot.tip_frame.CalcPoseInWorld(self._kin.context).translation())

    def _calc_distance(self, context, output):
        tip = self._tip_port.Eval(context)
        output.SetAtIndex(0, float(np.linalg.norm(self._goal - tip)))

    def _calc_wrenches(self, context, output):
        q = self._position_port.Eval(context)
        error = self._goal - self._tip_port.Eval(context)
        distance = float(np.linalg.norm(error))
        if distance <= self._tolerance:
            output.set_value(PseudoWrenches(halt=True))
            return
        force = (self._gain / distance) * error
        dx = self._goal[0] - q[self._i_x]
        dy = self._goal[1] - q[self._i_y]
        steer = 0.0
        if dx * dx + dy * dy > 1e-12:
            steer = self._steer_gain * wrap_angle(math.atan2(dy, dx) - q[self._i_steer])
        output.set_value(PseudoWrenches(
            body=self._body, p_BP=self._p_BP, force=force.reshape(1, 3),
            torque=np.zeros((1, 3)), source=["goal"], steer=steer,
            steer_by_source={"goal": steer}))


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


class Proximity:
    """Robot-obstacle pairs closer than the influence threshold, from one query.

    Per pair: signed distance (m), the robot geometry's id and part name, the
    obstacle's id and name, the closest point on the robot in its geometry frame,
    and the unit normal pointing away from the obstacle (world frame).
    """

    __slots__ = ("distance", "robot_id", "part", "obstacle_id", "obstacle", "p_GC",
                 "n_away")

    def __init__(self):
        self.distance: list[float] = []
        self.robot_id: list = []
        self.part: list[str] = []
        self.obstacle_id: list = []
        self.obstacle: list[str] = []
        self.p_GC: list[np.ndarray] = []
        self.n_away: list[np.ndarray] = []

    def __len__(self) -> int:
        return len(self.distance)

    def closest(self) -> tuple[float, str, str] | None:
        """(distance, robot part, obstacle) of the closest pair, or None."""
        if not self.distance:
            return None
        k = int(np.argmin(self.distance))
        return self.distance[k], self.part[k], self.obstacle[k]


def _cross(a, b) -> np.ndarray:
    """a x b for 3-vectors, without numpy.cross's per-call overhead."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class AvoidStaticObstacles(LeafSystem):
    """The avoid-static-obstacle schema for every obstacle at once (paper 4.2).

    Input  `query` (QueryObject) and `position` (nq).
    Output `proximity` (Proximity): the robot-obstacle pairs within the threshold,
           from one signed-distance query with `max_distance` = the threshold.
    Output `wrenches`: for each of those pairs:
           - joint repulsion: a geometry named `joint_*` is a spherical field about a
             joint; the force pushes the joint straight away from the obstacle, at
             the joint;
           - limb repulsion: a geometry named `limb_*` is a cylindrical field about
             the limb's axis; the force pushes its closest point away, applied as a
             force and a torque on the limb's joint (the body origin);
           - steering: for pairs with the base, a pseudo-torque turning the wheels
             toward the direction away from the obstacle, weighted by the profile.
    Output `clearance` (1): the smallest robot-obstacle signed distance in range,
           or the threshold when nothing is in range.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict,
                 obstacle_names: dict, *, profile: RepulsionProfile,
                 steer_gain: float = 1.0, joint_repulsion: bool = True,
                 limb_repulsion: bool = True):
        super().__init__()
        self._profile = profile
        self._steer_gain = float(steer_gain)
        self._i_steer = robot.q_index["steer"]
        kinds = {k for k, on in (("joint", joint_repulsion), ("limb", limb_repulsion))
                 if on}
        self._geoms = {gid: info for gid, info in robot_geometries.items()
                       if info.kind in kinds}
        self._parts = {gid: info.name for gid, info in robot_geometries.items()}
        self._obstacles = dict(obstacle_names)
        self._sources = {gid: f"obstacle:{name}" for gid, name in obstacle_names.items()}
        self._base_body = robot.base_body
        self._query_port = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._proximity_port = self.DeclareAbstractOutputPort(
            "proximity", lambda: AbstractValue.Make(Proximity()), self._calc_proximity)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches)
        self.DeclareVectorOutputPort("clearance", BasicVector(1), self._calc_clearance)

    @property
    def influence(self) -> float:
        return self._profile.influence

    def _calc_proximity(self, context, output):
        query = self._query_port.Eval(context)
        prox = Proximity()
        obstacles, parts = self._obstacles, self._parts
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(
                self._profile.influence):
            a, b = pair.id_A, pair.id_B
            if a in obstacles and b in parts:
                robot_id, obstacle_id, p_GC, n = b, a, pair.p_BCb, -pair.nhat_BA_W
            elif b in obstacles and a in parts:
                robot_id, obstacle_id, p_GC, n = a, b, pair.p_ACa, pair.nhat_BA_W
            else:
                continue
            prox.distance.append(pair.distance)
            prox.robot_id.append(robot_id)
            prox.part.append(parts[robot_id])
            prox.obstacle_id.append(obstacle_id)
            prox.obstacle.append(obstacles[obstacle_id])
            prox.p_GC.append(p_GC)
            prox.n_away.append(n)
        output.set_value(prox)

    def _calc_clearance(self, context, output):
        prox = self._proximity_port.Eval(context)
        output.SetAtIndex(0, min(prox.distance, default=self._profile.influence))

    def _calc_wrenches(self, context, output):
        prox = self._proximity_port.Eval(context)
        if not len(prox):
            output.set_value(PseudoWrenches())
            return
        query = self._query_port.Eval(context)
        steer_angle = self._position_port.Eval(context)[self._i_steer]
        body, p_BP, force, torque, source = [], [], [], [], []
        steer_by_source: dict[str, float] = {}
        for k, distance in enumerate(prox.distance):
            info = self._geoms.get(prox.robot_id[k])
            if info is None:
                continue
            magnitude = self._profile(distance)
            if magnitude == 0.0:
                continue
            n_away = prox.n_away[k]
            f = magnitude * n_away
            key = self._sources[prox.obstacle_id[k]]
            body.append(info.body)
            force.append(f)
            source.append(key)
            if info.kind == "joint":
                p_BP.append(info.X_BG.translation())
                torque.append(np.zeros(3))
            else:
                R_WG = query.GetPoseInWorld(prox.robot_id[k]).rotation()
                p_BP.append(np.zeros(3))
                torque.append(_cross(R_WG.multiply(prox.p_GC[k] - info.p_GBo), f))
            if info.body == self._base_body and (n_away[0] or n_away[1]):
                away = math.atan2(n_away[1], n_away[0])
                s = (self._steer_gain * magnitude / self._profile.gain
                     * wrap_angle(away - steer_angle))
                steer_by_source[key] = steer_by_source.get(key, 0.0) + s
        output.set_value(PseudoWrenches(
            body=body, p_BP=p_BP, force=force, torque=torque, source=source,
            steer=sum(steer_by_source.values()), steer_by_source=steer_by_source))
