"""Motor schemas (paper 2.3, 4.1, 4.2), each a Drake LeafSystem with a pseudo-wrench output.

- `MoveToGoal`: a constant-magnitude pseudo-force on the end effector toward the goal
  (eq. 2), a steering pseudo-torque proportional to the angle between the wheels and
  the line from the base to the goal (4.1), and the goal-reached test (4, step 1).
- `MoveToWaypoint`: the same pull on the base toward a waypoint the pilot sets.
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

from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.core.robot import ARM_JOINTS, RobotModel, arm_reach, horizontal_reach


def wrap_angle(a: float) -> float:
    """The angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


REACHING_BACK = 0.05  # m: an arm whose tip is this far behind the waist axis


def waist_detour(waist: float, bearing: float, limit: float,
                 tolerance: float = 0.2, reach: float = 1.0) -> float:
    """+1 or -1, the way the waist must turn to point the arm at `bearing` (rad,
    world frame: the base never turns) when the short way crosses the blind sector
    beyond its limits (+-`limit`); 0 when the short way is open or the waist is
    within `tolerance` of where it must go. `reach` is `robot.arm_reach`: an arm
    reaching back over the top (reach < -REACHING_BACK) points opposite to the
    waist, which must then point at the bearing + pi; an arm nearly upright keeps
    the waist's own direction, so the target does not flip as it passes upright."""
    if reach < -REACHING_BACK:
        bearing = wrap_angle(bearing + math.pi)
    target = min(max(bearing, -limit), limit)
    short = wrap_angle(bearing - waist)
    if abs(target - waist) < tolerance or (short > 0) == (target > waist):
        return 0.0
    return 1.0 if target > waist else -1.0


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
    Optional input `gain_scale` (1): multiplies f_c (the pilot lowers it to follow
    an obstacle's boundary).

    Standoff (beyond the paper; off when `standoff` is 0): once the base is nearer
    the goal, horizontally, than r* = (the arm's reach at the goal's height) -
    `standoff_slack`, a force of `standoff` * min(1, (r* - r) / `standoff_ramp`)
    pushes the base straight away from it. Eq. 2 alone gives the base only the
    horizontal part of the tip's pull, nothing once the tip is over the goal, so a
    base that came too near holds the arm folded against it: for a low goal the
    wrist meets the base (self-avoidance stalls it), for any goal the arm is
    crowded. The standoff leaves the arm the room its reach needs.

    Unwinding (beyond the paper; off when `unwind` is 0): the base never turns, so
    the waist alone points the arm, and its range (+-175 deg) leaves a blind sector
    behind it. When the goal's bearing lies across that sector from the waist, the
    tip's pull turns the waist the short way, into its limit, where joint-limit
    avoidance holds it: a dead stop. Then a pseudo-torque of `unwind` turns the
    waist the long way round, the only way to the goal's bearing. Optional input
    `unwind_scale` (1) gates it: the pilot turns it on only once the waist is
    pinned at its limit (on its own it would also swing the arm round whenever the
    base passes beside the goal, which costs more than it saves).
    """

    def __init__(self, robot: RobotModel, goal, *, gain: float = 1.0,
                 steer_gain: float = 1.0, tolerance: float = 0.02,
                 standoff: float = 0.0, standoff_slack: float = 0.05,
                 standoff_ramp: float = 0.1, unwind: float = 0.0):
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
        self._standoff = float(standoff)
        self._standoff_radius = horizontal_reach(self._goal[2]) - float(standoff_slack)
        self._standoff_ramp = float(standoff_ramp)
        self._base_body = robot.base_body
        self._unwind = float(unwind)
        self._i_waist = robot.q_index["waist"]
        self._i_bend = [robot.q_index[n] for n in ("shoulder", "elbow", "wrist_tilt")]
        self._waist_limit = float(robot.q_upper[self._i_waist])
        waist = robot.plant.GetJointByName("waist", robot.instance)
        self._waist_bodies = [int(waist.child_body().index()),
                              int(waist.parent_body().index())]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._scale_port = self.DeclareVectorInputPort("gain_scale", 1)
        self._unwind_port = self.DeclareVectorInputPort("unwind_scale", 1)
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
        scale = (self._scale_port.Eval(context)[0] if self._scale_port.HasValue(context)
                 else 1.0)
        force = (self._gain * scale / distance) * error
        dx = self._goal[0] - q[self._i_x]
        dy = self._goal[1] - q[self._i_y]
        steer = 0.0
        if dx * dx + dy * dy > 1e-12:
            steer = self._steer_gain * wrap_angle(math.atan2(dy, dx) - q[self._i_steer])
        zero = np.zeros(3)
        body, forces, torques, source = [self._body[0]], [force], [zero], ["goal"]
        r = math.hypot(dx, dy)
        if self._standoff > 0.0 and 1e-9 < r < self._standoff_radius:
            push = self._standoff * min(1.0, (self._standoff_radius - r)
                                        / self._standoff_ramp) / r
            body.append(self._base_body)
            forces.append(np.array([-push * dx, -push * dy, 0.0]))
            torques.append(zero)
            source.append("standoff")
        turn = self._unwind_torque(context, q, dx, dy) if self._unwind > 0.0 else 0.0
        if turn:
            body += self._waist_bodies
            forces += [zero, zero]
            torques += [np.array([0.0, 0.0, turn]), np.array([0.0, 0.0, -turn])]
            source += ["unwind", "unwind"]
        # Only the tip's row has a point off its body's origin.
        p_BP = np.zeros((len(body), 3))
        p_BP[0] = self._p_BP[0]
        output.set_value(PseudoWrenches(
            body=body, p_BP=p_BP, force=forces, torque=torques, source=source,
            steer=steer, steer_by_source={"goal": steer}))

    def _unwind_torque(self, context, q, dx: float, dy: float) -> float:
        """The waist pseudo-torque (about the world's z, which the base never
        leaves) that turns the waist the long way when the short way to the goal's
        bearing crosses the blind sector; 0 otherwise, or while the `unwind_scale`
        input, when connected (the pilot's switch), is 0."""
        scale = (self._unwind_port.Eval(context)[0]
                 if self._unwind_port.HasValue(context) else 1.0)
        if scale == 0.0 or dx * dx + dy * dy < 1e-12:
            return 0.0
        return scale * self._unwind * waist_detour(
            q[self._i_waist], math.atan2(dy, dx), self._waist_limit,
            reach=arm_reach(*q[self._i_bend]))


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
    """

    __slots__ = ("distance", "robot_id", "part", "obstacle_id", "obstacle", "p_GC",
                 "n_away", "self_distance", "self_ids", "self_parts", "self_points",
                 "self_normal")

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

    def __len__(self) -> int:
        return len(self.distance)

    def closest(self) -> tuple[float, str, str] | None:
        """(distance, robot part, obstacle) of the closest obstacle pair, or None."""
        if not self.distance:
            return None
        k = int(np.argmin(self.distance))
        return self.distance[k], self.part[k], self.obstacle[k]


_ZERO = np.zeros(3)
_ZERO.flags.writeable = False


def _cross(a, b) -> np.ndarray:
    """a x b for 3-vectors, without numpy.cross's per-call overhead."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


class AvoidStaticObstacles(LeafSystem):
    """The avoid-static-obstacle schema for every obstacle at once (paper 4.2).

    Input  `query` (QueryObject) and `position` (nq).
    Output `proximity` (Proximity): the pairs in range, from one signed-distance
           query with `max_distance` = the largest threshold in use.
    Output `wrenches`: for each robot-obstacle pair closer than the threshold:
           - joint repulsion: a geometry named `joint_*` is a spherical field about a
             joint; the force pushes the joint straight away from the obstacle, at
             the joint;
           - limb repulsion: a geometry named `limb_*` is a cylindrical field about
             the limb's axis; the force pushes its closest point away, applied as a
             force and a torque on the limb's joint (the body origin);
           - steering: for pairs with the base, a pseudo-torque turning the wheels
             toward the direction away from the obstacle, weighted by the profile.
           Beyond the paper, when switched on:
           - self-avoidance (`self_profile`): the robot's own non-adjacent pairs
             repel each other, equal and opposite pseudo-forces at their closest
             points (internal forces: they cancel on the base joints);
           - circulation (`circulation` > 0): a force on the base along z x R, R the
             summed horizontal repulsion on the robot (which J^T carries to the
             base joints), so the base goes around rather than stops.
             Its sense is chosen once, toward the goal's side, when obstacles come
             into range and kept until none is: one sense for all obstacles in
             range, so neighbours cannot cancel each other. With `route_heading`
             connected (the pilot's navigator), the side is the planned route's
             instead: toward its waypoint, where the shortest way round goes.
             The optional input `repulsion_scale` (the pilot's final approach)
             scales it with the repulsion: at full strength against scaled fields
             it would drive the base round the obstacle, away from the goal.
           - goal relief (`goal_relief` = rho > 0): within rho of the goal the arm's
             repulsion is scaled by (d_goal / rho)^2, so a goal next to an obstacle
             stays reachable (Ge and Cui 2000's goal-nonreachable-with-obstacles-
             nearby fix); the base's repulsion is kept, and the velocity damper
             still bounds the approach.
    Output `clearance` (1): the smallest robot-obstacle signed distance in range,
           or the threshold when nothing is in range.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict,
                 obstacle_names: dict, *, profile: RepulsionProfile,
                 steer_gain: float = 1.0, joint_repulsion: bool = True,
                 limb_repulsion: bool = True, self_profile: RepulsionProfile | None = None,
                 circulation: float = 0.0, goal=None, period: float = 0.01,
                 circulation_input: bool = False, goal_relief: float = 0.0,
                 sense_from_route: bool = False):
        super().__init__()
        self._profile = profile
        self._self_profile = self_profile
        self._steer_gain = float(steer_gain)
        self._i_steer = robot.q_index["steer"]
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        kinds = {k for k, on in (("joint", joint_repulsion), ("limb", limb_repulsion))
                 if on}
        self._infos = dict(robot_geometries)
        self._geoms = {gid: info for gid, info in robot_geometries.items()
                       if info.kind in kinds}
        self._parts = {gid: info.name for gid, info in robot_geometries.items()}
        self._obstacles = dict(obstacle_names)
        self._sources = {gid: f"obstacle:{name}" for gid, name in obstacle_names.items()}
        self._base_body = robot.base_body
        self._max_distance = max(profile.influence,
                                 self_profile.influence if self_profile else 0.0)
        self._circulation = float(circulation)
        self._goal = None if goal is None else np.asarray(goal, dtype=float)
        self._query_port = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._proximity_port = self.DeclareAbstractOutputPort(
            "proximity", lambda: AbstractValue.Make(Proximity()), self._calc_proximity)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc_wrenches)
        self.DeclareVectorOutputPort("clearance", BasicVector(1), self._calc_clearance)
        self._goal_relief = float(goal_relief)
        self._goal_distance_port = None
        if self._goal_relief > 0.0:
            self._goal_distance_port = self.DeclareVectorInputPort("goal_distance", 1)
        self._sense = None
        self._scale_port = self._repulsion_port = None
        if circulation_input:
            self._scale_port = self.DeclareVectorInputPort("circulation_scale", 1)
            self._repulsion_port = self.DeclareVectorInputPort("repulsion_scale", 1)
        if self._circulation > 0.0 or circulation_input:
            if self._goal is None:
                raise ValueError("circulation needs the goal")
            self._sense = self.DeclareDiscreteState(1)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update_sense)
        self._route_port = None
        if sense_from_route and self._sense is not None:
            self._route_port = self.DeclareVectorInputPort("route_heading", 3)

    @property
    def influence(self) -> float:
        return self._profile.influence

    def _calc_proximity(self, context, output):
        query = self._query_port.Eval(context)
        prox = Proximity()
        obstacles, parts = self._obstacles, self._parts
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(self._max_distance):
            a, b = pair.id_A, pair.id_B
            if a in obstacles and b in parts:
                robot_id, obstacle_id, p_GC, n = b, a, pair.p_BCb, -pair.nhat_BA_W
            elif b in obstacles and a in parts:
                robot_id, obstacle_id, p_GC, n = a, b, pair.p_ACa, pair.nhat_BA_W
            elif a in parts and b in parts:
                if pair.distance >= SELF_RANGE:
                    continue
                prox.self_distance.append(pair.distance)
                prox.self_ids.append((a, b))
                prox.self_parts.append((parts[a], parts[b]))
                prox.self_points.append((pair.p_ACa, pair.p_BCb))
                prox.self_normal.append(pair.nhat_BA_W)
                continue
            else:
                continue
            if pair.distance >= self._profile.influence:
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

    def _base_repulsion(self, prox) -> np.ndarray:
        """R: the horizontal sum of the repulsive forces in range, on every part of
        the robot. Through J^T it is what the obstacles push the base with (the arm
        rides on the base), so the base circulates when its arm, reaching ahead,
        meets an obstacle first."""
        R = np.zeros(2)
        for k, distance in enumerate(prox.distance):
            if prox.robot_id[k] in self._geoms:
                R += self._profile(distance) * prox.n_away[k][:2]
        return R

    def _circulation_gain(self, context) -> tuple[float, bool]:
        """(gain, following): the gain, scaled by the pilot's input when connected;
        a scale above 1 is the pilot's boundary following, which keeps the sense
        and, with `circulation` 0 (off), switches it on at the scale itself."""
        if self._scale_port is None or not self._scale_port.HasValue(context):
            return self._circulation, False
        scale = self._scale_port.Eval(context)[0]
        following = scale > 1.0
        if self._circulation:
            return self._circulation * scale, following
        return (scale if following else 0.0), following

    def _update_sense(self, context, discrete_state):
        sense = context.get_discrete_state(self._sense).get_value()[0]
        R = self._base_repulsion(self._proximity_port.Eval(context))
        _, following = self._circulation_gain(context)
        if not R.any():
            sense = sense if following else 0.0
        elif sense == 0.0:
            q = self._position_port.Eval(context)
            g = self._goal[:2] - q[self._i_xy]
            if self._route_port is not None and self._route_port.HasValue(context):
                wx, wy, ok = self._route_port.Eval(context)
                if ok and (wx, wy) != tuple(q[self._i_xy]):
                    g = np.array([wx, wy]) - q[self._i_xy]
            sense = 1.0 if (-R[1] * g[0] + R[0] * g[1]) >= 0.0 else -1.0
        discrete_state.set_value(self._sense, [sense])

    def _limb_wrench(self, query, gid, p_GC, f, out):
        info = self._infos[gid]
        R_WG = query.GetPoseInWorld(gid).rotation()
        out[0].append(info.body)
        out[1].append(_ZERO)
        out[2].append(f)
        out[3].append(_cross(R_WG.multiply(p_GC - info.p_GBo), f))

    def _calc_wrenches(self, context, output):
        prox = self._proximity_port.Eval(context)
        has_self = self._self_profile is not None and prox.self_distance
        if not len(prox) and not has_self:
            output.set_value(NO_WRENCHES)
            return
        query = self._query_port.Eval(context)
        steer_angle = self._position_port.Eval(context)[self._i_steer]
        body, p_BP, force, torque, source = [], [], [], [], []
        rows = (body, p_BP, force, torque)
        steer_by_source: dict[str, float] = {}
        scale = 1.0
        if self._repulsion_port is not None and self._repulsion_port.HasValue(context):
            scale = self._repulsion_port.Eval(context)[0]
        relief = scale
        if self._goal_distance_port is not None:
            d_goal = self._goal_distance_port.Eval(context)[0]
            relief *= min(1.0, d_goal / self._goal_relief) ** 2
        R = np.zeros(2)  # _base_repulsion, summed on the way
        for k, distance in enumerate(prox.distance):
            gid = prox.robot_id[k]
            info = self._geoms.get(gid)
            if info is None:
                continue
            magnitude = self._profile(distance)
            n_away = prox.n_away[k]
            R += magnitude * n_away[:2]
            magnitude *= relief if info.body != self._base_body else scale
            if magnitude == 0.0:
                continue
            f = magnitude * n_away
            key = self._sources[prox.obstacle_id[k]]
            source.append(key)
            if info.kind == "joint":
                body.append(info.body)
                p_BP.append(info.p_BG)
                force.append(f)
                torque.append(_ZERO)
            else:
                self._limb_wrench(query, gid, prox.p_GC[k], f, rows)
            if info.body == self._base_body and (n_away[0] or n_away[1]):
                away = math.atan2(n_away[1], n_away[0])
                s = (self._steer_gain * magnitude / self._profile.gain
                     * wrap_angle(away - steer_angle))
                steer_by_source[key] = steer_by_source.get(key, 0.0) + s
        gain = self._circulation_gain(context)[0] if self._sense is not None else 0.0
        if gain > 0.0:
            sense = context.get_discrete_state(self._sense).get_value()[0]
            if sense != 0.0 and R.any():
                # Scaled with the repulsion it turns (the pilot's final approach).
                f = gain * scale * sense * np.array([-R[1], R[0], 0.0])
                body.append(self._base_body)
                p_BP.append(np.zeros(3))
                force.append(f)
                torque.append(np.zeros(3))
                source.append("circulation")
                s = (self._steer_gain * math.hypot(f[0], f[1]) / self._profile.gain
                     * wrap_angle(math.atan2(f[1], f[0]) - steer_angle))
                steer_by_source["circulation"] = s
        if has_self:
            for k, distance in enumerate(prox.self_distance):
                magnitude = scale * self._self_profile(distance)
                if magnitude == 0.0:
                    continue
                a, b = prox.self_ids[k]
                f = magnitude * prox.self_normal[k]
                p_A, p_B = prox.self_points[k]
                self._limb_wrench(query, a, p_A, f, rows)
                self._limb_wrench(query, b, p_B, -f, rows)
                name = "self:{}-{}".format(*prox.self_parts[k])
                source += [name, name]
        output.set_value(PseudoWrenches(
            body=body, p_BP=p_BP, force=force, torque=torque, source=source,
            steer=sum(steer_by_source.values()), steer_by_source=steer_by_source))


def _gain_with_extra(gain: float, port, context) -> float:
    """`gain` plus the optional input's value, when that input is connected."""
    return gain + port.Eval(context)[0] if port.HasValue(context) else gain


class Noise(LeafSystem):
    """The noise schema (paper 2.3, Arkin 1989): a random pseudo-force on the base.

    A horizontal force of magnitude `gain` whose direction is drawn afresh every
    `persistence` seconds, with a steering pseudo-torque toward it. The direction in
    window k is drawn from numpy's generator seeded with (seed, k), so a run is the
    same every time and needs no state.
    Input `position` (nq); optional input `extra_gain` (1), added to `gain` (the
    pilot's switch); output `wrenches`.
    """

    def __init__(self, robot: RobotModel, *, gain: float, persistence: float,
                 seed: int, steer_gain: float = 1.0):
        super().__init__()
        if not persistence > 0:
            raise ValueError(f"persistence must be positive, got {persistence}")
        self._gain, self._persistence = float(gain), float(persistence)
        self._seed = int(seed)
        self._steer_gain = float(steer_gain)
        self._base = np.array([robot.base_body])
        self._i_steer = robot.q_index["steer"]
        self._window = -1
        self._angle = 0.0
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._extra_port = self.DeclareVectorInputPort("extra_gain", 1)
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
        gain = _gain_with_extra(self._gain, self._extra_port, context)
        if gain == 0.0:
            output.set_value(NO_WRENCHES)
            return
        a = self.direction(context.get_time())
        steer = self._steer_gain * wrap_angle(
            a - self._position_port.Eval(context)[self._i_steer])
        output.set_value(PseudoWrenches(
            body=self._base, p_BP=np.zeros((1, 3)),
            force=[[gain * math.cos(a), gain * math.sin(a), 0.0]],
            torque=np.zeros((1, 3)), source=["noise"], steer=steer,
            steer_by_source={"noise": steer}))


AVOID_PAST_IGNORED = 4  # avoid-past: the most recent stored positions never repel


class AvoidPast(LeafSystem):
    """The avoid-past schema (paper 2.3, Balch and Arkin 1993): repulsion from where
    the base has recently been.

    Every `period` seconds the base position is stored (the last `memory` of them,
    as discrete state). Each stored position older than `ignore_recent` samples
    repels the base within `radius`, linearly from zero at the radius to `gain` at
    the point, with a steering pseudo-torque away.
    Input `position` (nq); optional input `extra_gain` (1), added to `gain` (the
    pilot's switch); output `wrenches`.
    """

    def __init__(self, robot: RobotModel, *, gain: float, radius: float,
                 period: float = 0.5, memory: int = 40,
                 ignore_recent: int = AVOID_PAST_IGNORED,
                 steer_gain: float = 1.0):
        super().__init__()
        self._gain, self._radius = float(gain), float(radius)
        self._memory, self._ignore = int(memory), int(ignore_recent)
        self._steer_gain = float(steer_gain)
        self._base = np.array([robot.base_body])
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        # State: `memory` positions (x, y) then the number stored so far.
        self._state = self.DeclareDiscreteState(np.zeros(2 * self._memory + 1))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._extra_port = self.DeclareVectorInputPort("extra_gain", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._store)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _store(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        n = int(x[-1])
        points = x[:-1].reshape(self._memory, 2)
        points = np.roll(points, -1, axis=0)
        points[-1] = self._position_port.Eval(context)[self._i_xy]
        discrete_state.set_value(self._state, np.concatenate(
            (points.reshape(-1), [min(n + 1, self._memory)])))

    def _calc(self, context, output):
        x = context.get_discrete_state(self._state).get_value()
        n = int(x[-1]) - self._ignore
        gain = _gain_with_extra(self._gain, self._extra_port, context)
        if n <= 0 or gain == 0.0:
            output.set_value(NO_WRENCHES)
            return
        points = x[:-1].reshape(self._memory, 2)[-int(x[-1]):-self._ignore]
        q = self._position_port.Eval(context)
        d = q[self._i_xy] - points
        r = np.linalg.norm(d, axis=1)
        near = (r < self._radius) & (r > 1e-9)
        if not near.any():
            output.set_value(NO_WRENCHES)
            return
        f = (gain * (self._radius - r[near]) / self._radius / r[near]) @ d[near]
        steer = self._steer_gain * (np.linalg.norm(f) / gain) * wrap_angle(
            math.atan2(f[1], f[0]) - q[self._i_steer])
        output.set_value(PseudoWrenches(
            body=self._base, p_BP=np.zeros((1, 3)), force=[[f[0], f[1], 0.0]],
            torque=np.zeros((1, 3)), source=["avoid_past"], steer=steer,
            steer_by_source={"avoid_past": steer}))


class MoveToWaypoint(LeafSystem):
    """Move-to-goal for the base (paper 4.1's schema, aimed at a waypoint): a
    horizontal pseudo-force of the input's gain on the base toward the waypoint,
    with a steering pseudo-torque toward it. The pilot sets the waypoint along a
    planned route (navigator) and the gain to 0 when no route is followed.
    Inputs `position` (nq) and `waypoint` (3: x, y, gain); output `wrenches`.
    """

    def __init__(self, robot: RobotModel, *, steer_gain: float = 1.0):
        super().__init__()
        self._steer_gain = float(steer_gain)
        self._base = np.array([robot.base_body])
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._waypoint_port = self.DeclareVectorInputPort("waypoint", 3)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        wx, wy, gain = self._waypoint_port.Eval(context)
        q = self._position_port.Eval(context)
        dx, dy = wx - q[self._i_xy[0]], wy - q[self._i_xy[1]]
        r = math.hypot(dx, dy)
        if gain == 0.0 or r < 1e-9:
            output.set_value(NO_WRENCHES)
            return
        steer = self._steer_gain * wrap_angle(math.atan2(dy, dx) - q[self._i_steer])
        output.set_value(PseudoWrenches(
            body=self._base, p_BP=np.zeros((1, 3)),
            force=[[gain * dx / r, gain * dy / r, 0.0]], torque=np.zeros((1, 3)),
            source=["waypoint"], steer=steer, steer_by_source={"waypoint": steer}))


class AvoidJointLimits(LeafSystem):
    """Joint-limit avoidance (beyond the paper): pushes arm joints off their limits.

    Within `margin` (rad) of a limit, a pseudo-torque rising linearly from zero to
    `gain` at the limit turns the joint back. It is expressed as pseudo-wrenches, like
    every schema's output: a torque about the joint's axis on the child body and the
    opposite torque on the parent body, so J^T maps it onto that joint alone.
    Input `position` (nq); optional input `gain_scale` (1), multiplying `gain` (the
    pilot's final approach); output `wrenches`.
    """

    def __init__(self, robot: RobotModel, *, gain: float, margin: float):
        super().__init__()
        if not margin > 0:
            raise ValueError(f"margin must be positive, got {margin}")
        plant = robot.plant
        self._gain, self._margin = float(gain), float(margin)
        self._kin = _RobotKinematics(robot)
        self._joints = []
        for name in ARM_JOINTS:
            joint = plant.GetJointByName(name, robot.instance)
            self._joints.append((
                robot.q_index[name], robot.q_lower[robot.q_index[name]],
                robot.q_upper[robot.q_index[name]], joint.frame_on_child(),
                joint.revolute_axis(), int(joint.child_body().index()),
                int(joint.parent_body().index()), name))
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._scale_port = self.DeclareVectorInputPort("gain_scale", 1)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def _calc(self, context, output):
        q = self._position_port.Eval(context)
        gain = self._gain
        if self._scale_port.HasValue(context):
            gain *= self._scale_port.Eval(context)[0]
        body, torque, source = [], [], []
        for i, lo, hi, frame, axis, child, parent, name in self._joints:
            push = 0.0
            if q[i] - lo < self._margin:
                push = gain * (self._margin - (q[i] - lo)) / self._margin
            elif hi - q[i] < self._margin:
                push = -gain * (self._margin - (hi - q[i])) / self._margin
            if push == 0.0:
                continue
            self._kin.set(q)
            a_W = frame.CalcRotationMatrixInWorld(self._kin.context).multiply(axis)
            body += [child, parent]
            torque += [push * a_W, -push * a_W]
            source += [f"joint_limit:{name}"] * 2
        n = len(body)
        output.set_value(PseudoWrenches(
            body=body, p_BP=np.zeros((n, 3)), force=np.zeros((n, 3)), torque=torque,
            source=source))
