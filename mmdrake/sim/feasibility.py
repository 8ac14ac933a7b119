"""Feasibility of a goal: a collision-free final pose that puts the gripper tip on it.

Whether a goal can be reached at all is a check, not a height rule: Drake's
InverseKinematics over the whole chain, the base's position free (inside the
room), the joints within their limits, the tip on the goal, and every pair of
collision shapes SceneGraph queries (the robot against the obstacles, and the
robot's own pairs of `robot.SELF_PAIRS`) at least `clearance` apart. The problem is
non-convex: several initial guesses, seeded, are tried in turn (the base around the
goal, the arm pointed at the goal; of many drawn, the ones clearest of the
obstacles, the start's side first among equals). A solver's
answer is kept only if SceneGraph's signed distances and the tip's forward
kinematics confirm it, so a pose returned is collision-free; None says no guess led
to one, and the goal is taken as unreachable (a local solver can miss a pose that
exists: more tries make that rarer, never impossible).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder

from mmdrake.core.robot import BASE_RADIUS, RobotModel, add_robot, horizontal_reach
from mmdrake.pilot.navigator import footprint
from mmdrake.sim import config as sc
from mmdrake.sim.world import add_obstacles, self_pair_filter

CLEARANCE = 0.005     # m, the least distance between any two shapes the pose keeps
TOLERANCE = 0.003     # m, the tip within this of the goal, along each axis
TRIES = 6             # initial guesses solved from
CANDIDATES = 8        # guesses drawn per guess solved from (the clearest are kept)
INFLUENCE = 0.05      # m, pairs farther than clearance + this are not constrained
APPROACH_DISTANCES = (0.35, 0.5, 0.7, 0.9)  # m, how far back a final pose's approach may be
UNFOLD_STEPS = 16  # poses checked on the arm's way from its carry pose to the final pose
APPROACH_STEP = 0.02  # m, the poses checked on the way back, this far apart


class ReachProblem:
    """The robot and the obstacles in a diagram of their own, for collision-free
    inverse kinematics and for checking poses with SceneGraph's distances."""

    def __init__(self, obstacles: Sequence[sc.Obstacle], room=(8.0, 8.0)):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        instance = add_robot(plant)
        add_obstacles(plant, obstacles)
        plant.Finalize()
        self.robot = RobotModel(plant, instance)
        geometries = self.robot.collision_geometries(scene_graph.model_inspector())
        scene_graph.collision_filter_manager().Apply(self_pair_filter(geometries))
        self.plant, self.scene_graph = plant, scene_graph
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self.context)
        self.room = (float(room[0]), float(room[1]))

    def min_distance(self, q) -> float:
        """The least signed distance (m) over the queried pairs at positions q
        (inf when no pair is within 1 m)."""
        self.plant.SetPositions(self.plant_context, np.asarray(q, dtype=float))
        query = self.scene_graph.get_query_output_port().Eval(self._sg_context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(1.0)
        return min((p.distance for p in pairs), default=math.inf)

    def tip(self, q) -> np.ndarray:
        """The gripper tip's position (world frame) at positions q."""
        self.plant.SetPositions(self.plant_context, np.asarray(q, dtype=float))
        return self.robot.tip_frame.CalcPoseInWorld(self.plant_context).translation()

    def guesses(self, goal, start=None, tries: int = TRIES, seed: int = 0, bases=None):
        """`tries` initial guesses (positions), seeded: the base on a ring round the
        goal within the arm's reach, the first toward `start` (x, y) when given, the
        rest spread round, or with `bases` (an array of (x, y)) at places drawn from
        them; the waist pointed at the goal, the arm's bends drawn."""
        rng = np.random.default_rng(seed)
        goal = np.asarray(goal, dtype=float)
        first = (math.atan2(start[1] - goal[1], start[0] - goal[0]) if start is not None
                 else float(rng.uniform(-math.pi, math.pi)))
        reach = horizontal_reach(goal[2])
        idx = self.robot.q_index
        out = []
        for i in range(tries):
            bearing = first + 2 * math.pi * i / tries
            if i:
                bearing += float(rng.uniform(-0.4, 0.4))
            near = min(BASE_RADIUS + 0.12, reach)
            r = float(rng.uniform(near, max(reach - 0.03, near)))
            if bases is not None:
                x, y = bases[int(rng.integers(len(bases)))] - goal[:2]
                bearing, r = math.atan2(y, x), math.hypot(x, y)
            q = self.robot.default_positions()
            q[idx["base_x"]] = goal[0] + r * math.cos(bearing)
            q[idx["base_y"]] = goal[1] + r * math.sin(bearing)
            q[idx["waist"]] = math.remainder(bearing + math.pi, 2 * math.pi)
            q[idx["shoulder"]] = float(rng.uniform(0.4, 1.5))
            q[idx["elbow"]] = float(rng.uniform(0.0, 1.2))
            q[idx["wrist_tilt"]] = float(rng.uniform(0.0, 1.0))
            out.append(q)
        return out

    def ranked_guesses(self, goal, start=None, tries: int = TRIES, seed: int = 0,
                       bases=None):
        """The `tries` clearest of CANDIDATES x `tries` guesses (by SceneGraph's
        least distance at the guess, the drawing order breaking ties): in clutter
        most guesses put the base in an obstacle."""
        drawn = self.guesses(goal, start, CANDIDATES * tries, seed, bases)
        clear = [min(self.min_distance(q), 1.0) for q in drawn]
        order = sorted(range(len(drawn)), key=lambda i: -clear[i])
        return [drawn[i] for i in order[:tries]]

    def _program(self, goal, clearance: float, tolerance: float, within=None):
        ik = InverseKinematics(self.plant, self.plant_context, with_joint_limits=True)
        q = ik.q()
        idx = self.robot.q_index
        prog = ik.get_mutable_prog()
        for k, (name, side) in enumerate((("base_x", self.room[0]),
                                          ("base_y", self.room[1]))):
            lo, hi = BASE_RADIUS, side - BASE_RADIUS
            if within is not None:  # the base in the square (x, y) +- r
                lo, hi = max(lo, within[k] - within[2]), min(hi, within[k] + within[2])
            prog.AddBoundingBoxConstraint(lo, hi, q[idx[name]])
        prog.AddBoundingBoxConstraint(0.0, 0.0, q[idx["steer"]])
        ik.AddPositionConstraint(self.robot.tip_frame, np.zeros(3),
                                 self.plant.world_frame(), goal - tolerance,
                                 goal + tolerance)
        ik.AddMinimumDistanceLowerBoundConstraint(clearance, INFLUENCE)
        return ik, prog

    def accepts(self, q, goal, clearance: float = CLEARANCE,
                tolerance: float = TOLERANCE) -> bool:
        """Whether pose q is clear by `clearance` (SceneGraph, 1 mm slack) with the
        tip on the goal (within `tolerance` + 1 mm along each axis)."""
        near = np.all(np.abs(self.tip(q) - goal) <= tolerance + 1e-3)
        return bool(near) and self.min_distance(q) >= clearance - 1e-3

    def solve(self, goal, *, start=None, clearance: float = CLEARANCE,
              tolerance: float = TOLERANCE, tries: int = TRIES,
              seed: int = 0, bases=None, within=None) -> np.ndarray | None:
        """A collision-free final pose with the tip on `goal` (positions, the plant's
        order, which is the simulation's), or None when no guess led to one;
        `bases`: the guesses' base places drawn from these (x, y) (`guesses`);
        `within` (x, y, r): the base kept within r of (x, y) along each axis."""
        goal = np.asarray(goal, dtype=float).reshape(3)
        ik, prog = self._program(goal, clearance, tolerance, within)
        for guess in self.ranked_guesses(goal, start, tries, seed, bases):
            result = Solve(prog, guess)
            if not result.is_success():
                continue
            q = result.GetSolution(ik.q())
            if self.accepts(q, goal, clearance, tolerance):
                return q
        return None


    def _clear(self, q, base, arm, clearance: float) -> bool:
        idx = self.robot.q_index
        moved = np.array(q, dtype=float)
        moved[idx["base_x"]], moved[idx["base_y"]] = base
        if arm is not None:
            moved[self.robot.arm_q] = arm
        lo, hi = BASE_RADIUS, np.array(self.room) - BASE_RADIUS
        return bool(np.all(base >= lo) and np.all(base <= hi)
                    and self.min_distance(moved) >= clearance)

    def unfolds(self, q, carry, clearance: float = CLEARANCE) -> bool:
        """Whether the arm's straight way in joint space from `carry` (the arm's
        joints) to pose q's, the base at q's place, is clear by `clearance`."""
        idx = self.robot.q_index
        base = np.array([q[idx["base_x"]], q[idx["base_y"]]], dtype=float)
        return self._unfolds_at(q, base, carry, clearance)

    def _unfolds_at(self, q, base, carry, clearance: float) -> bool:
        """Whether the arm's straight way in joint space from `carry` to pose q's,
        the base at `base`, is clear by `clearance` (UNFOLD_STEPS poses)."""
        arm = np.asarray(q, dtype=float)[self.robot.arm_q]
        return all(self._clear(q, base, carry + (arm - carry) * f, clearance)
                   for f in np.linspace(0.0, 1.0, UNFOLD_STEPS))

    def approach(self, q, directions, carry=None, clearance: float = CLEARANCE
                 ) -> tuple[tuple[float, float], bool]:
        """Where the base of pose q can start from to drive straight to its place
        with the arm held in the pose: APPROACH_DISTANCES (m) back along one of the
        (x, y) `directions`, the nearest with every pose on the way APPROACH_STEP
        apart clear by `clearance` and in the room, and, with `carry` (the arm's
        joints on the way there), the arm's straight way in joint space from carry
        to the pose's clear there too; with none, the longest clear way back.
        Returns the place and whether it is a full, clear one."""
        idx = self.robot.q_index
        base = np.array([q[idx["base_x"]], q[idx["base_y"]]], dtype=float)
        best, best_d = base, 0.0
        for distance in APPROACH_DISTANCES:
            for direction in directions:
                u = np.asarray(direction, dtype=float)
                u = u / np.linalg.norm(u)
                steps = max(int(math.ceil(distance / APPROACH_STEP)), 1)
                clear_d = 0.0
                for k in range(1, steps + 1):
                    d = distance * k / steps
                    if not self._clear(q, base + d * u, None, clearance):
                        break
                    clear_d = d
                if clear_d > best_d:
                    best, best_d = base + clear_d * u, clear_d
                if clear_d < distance - 1e-9:
                    continue
                start = base + distance * u
                if carry is None or self._unfolds_at(q, start, carry, clearance):
                    return (float(start[0]), float(start[1])), True
        return (float(best[0]), float(best[1])), False


def near_goal(obstacles: Sequence[sc.Obstacle], goal, extent: float) -> bool:
    """Whether some obstacle's footprint (at any height) comes within `extent` (m)
    of the goal in the plane."""
    gx, gy = goal[:2]
    for ob in obstacles:
        kind, x, y, ext = footprint(ob.shape, ob.position, top=math.inf)
        if kind == "circle":
            gap = math.hypot(gx - x, gy - y) - ext
        else:
            gap = math.hypot(max(abs(gx - x) - ext[0], 0.0), max(abs(gy - y) - ext[1], 0.0))
        if gap < extent:
            return True
    return False


def final_configuration(obstacles: Sequence[sc.Obstacle], goal, *, room=(8.0, 8.0),
                        start=None, clearance: float = CLEARANCE,
                        tolerance: float = TOLERANCE, tries: int = TRIES,
                        seed: int = 0) -> np.ndarray | None:
    """A collision-free final pose (the plant's positions) that puts the gripper tip
    on `goal` among `obstacles`, the base anywhere in the room; None when none of
    `tries` seeded initial guesses leads to one. Deterministic."""
    problem = ReachProblem(obstacles, room)
    return problem.solve(goal, start=start, clearance=clearance, tolerance=tolerance,
                         tries=tries, seed=seed)


def scenario_final_configuration(s: sc.Scenario, **options) -> np.ndarray | None:
    """`final_configuration` for a scenario's obstacles, goal, room and start."""
    return final_configuration(sc.static_obstacles(s), s.goal, room=s.room.size,
                               start=(s.start.base_x, s.start.base_y), **options)
