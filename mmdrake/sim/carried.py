"""The pilot's plan where obstacles hang above the base's way (beyond the paper;
paper 6: the planner configures the reactive layer).

When hanging obstacles close every way the timed motion keeps its margin on
(`motion_plan.needs_carry`), the pilot plans it with the arm tucked upright
(`carry.CarryMap`), before the run, to a final pose's place: a collision-free
pose by inverse kinematics whose arm unfolds clear there from its carry pose
(`carried_pose`). The arm is carried in that pose all the way (stage TIMED with a
final pose), then unfolds to it (`final_pose`'s stages). Without such a pose, or
without a motion to its place, the motion goes to the goal's reach and the arm
is tucked where it passes hanging obstacles (`carry.tuck_spans`); without that,
to the place of a pose whose arm meets an obstacle unfolding straight, with a way
in joint space there (`joint_path`); where no way keeps the wider margins, the
same at TIGHT_MARGIN.
"""

from __future__ import annotations

from mmdrake.core.robot import ARM_JOINTS
from mmdrake.extensions.move_to_configuration import arm_target
from mmdrake.pilot import carry
from mmdrake.pilot.carry import CarryMap, joined
from mmdrake.pilot.motion_plan import TIMED_MARGIN, ReachPlan, plan_to_reach, timed_slack
from mmdrake.pilot.navigator import base_region
from mmdrake.pilot.state import FinalPose, PilotEvent
from mmdrake.sim import config as sc
from mmdrake.sim.feasibility import ReachProblem
from mmdrake.sim.joint_path import plan_path

CARRIED_PRESTART = 60000  # (units of work): the carried motion's search before the start
CARRIED_TARGET = 0.1  # m: the carried motion ends this near its final pose's place
FINAL_CLEARANCE = 0.03  # m: the final pose's clearance from every shape (the damper's room)
FINAL_SEEDS = 4  # (count): IK seeds tried for a final pose
TIGHT_MARGIN = 0.02  # m: the carried motion's clearance where none keeps CARRY_MARGIN


def folded(arm):
    """The arm's joints (an array) folded upright over the base, the waist's kept."""
    out = arm.copy()
    out[[ARM_JOINTS.index(n) for n in ("shoulder", "elbow", "wrist_tilt")]] = 0.0
    return out


def carried_poses(robot, s: sc.Scenario, bases=None, folding=None):
    """Collision-free final poses by inverse kinematics, one from each of up to
    FINAL_SEEDS seeds, whose arm unfolds clear at their place from their carry
    pose (`feasibility.ReachProblem.unfolds`); each one's approach is its place.
    `bases`: the IK's guesses placed at these (x, y) (`ReachProblem.guesses`);
    `folding`: a list the poses (positions) whose arm does not unfold are added to."""
    problem = ReachProblem(sc.static_obstacles(s), s.room.size)
    for seed in range(FINAL_SEEDS):
        q = problem.solve(s.goal, start=(s.start.base_x, s.start.base_y),
                          clearance=FINAL_CLEARANCE, seed=seed, bases=bases)
        if q is None:
            continue
        if problem.unfolds(q, folded(arm_target(robot, q)), FINAL_CLEARANCE):
            yield pose_at(robot, q)
        elif folding is not None:
            folding.append(q)


def pose_at(robot, q, path=()) -> FinalPose:
    """The final pose of the positions `q` (its carry pose the arm folded at the
    base's place), with a joint-space `path` to it, if any."""
    idx = robot.q_index
    arm = arm_target(robot, q)
    base = (float(q[idx["base_x"]]), float(q[idx["base_y"]]))
    return FinalPose(base, tuple(arm.tolist()), base, tuple(folded(arm).tolist()),
                     path=path)


def _planned_poses(robot, s: sc.Scenario, folding):
    """For each pose of `folding` (positions), the pose with a way in joint space
    (`joint_path.plan_path`) from the arm tucked at its place, the waist at its
    own, to it, where one is found."""
    problem = ReachProblem(sc.static_obstacles(s), s.room.size)
    idx = robot.q_index
    cols = [idx["base_x"], idx["base_y"], *robot.arm_q]
    for q in folding:
        start = q.copy()
        start[[idx["shoulder"], idx["elbow"], idx["wrist_tilt"]]] = 0.0
        path = plan_path(problem, start, q, FINAL_CLEARANCE)
        if path is not None:
            yield pose_at(robot, q, tuple(tuple(p[cols].tolist()) for p in path))


def _joined_pose(poses, base_map, start, margin: float) -> FinalPose | None:
    """The first of `poses` whose place (within CARRIED_TARGET) a way keeping
    `margin` (m) on `base_map` joins to the start."""
    return next((f for f in poses if joined(
        base_map, base_region(base_map, f.base, CARRIED_TARGET), start, margin)), None)


def carried_plan(robot, s: sc.Scenario, known, room: float, start, waist: float,
                 events: list, sensed: bool = False
                 ) -> tuple[FinalPose | None, ReachPlan | None]:
    """The final pose (or None) and the carried timed motion's search, run before
    the start for up to CARRIED_PRESTART units each (None: none found a motion,
    the pilot plans as without hanging obstacles): to the place (within
    CARRIED_TARGET) of the first of `carried_poses` that a way keeping
    TIMED_MARGIN, else carry.CARRY_MARGIN, on the CarryMap joins to the start
    (where the IK finds poses but none joined, more guessed from the places of
    the goal's reach the base gets to, `carry.joined_places`); else to the goal's
    reach, at the same margins; else to the place of a pose whose arm does not
    unfold straight, with a way in joint space to it (`_planned_poses`); without
    any, the same at TIGHT_MARGIN. The decision is added to `events`. `sensed`:
    no final pose (the obstacles are not all known)."""
    base_map = CarryMap(known, 0.0, room)
    folding = []
    poses = [] if sensed else list(carried_poses(robot, s, folding=folding))
    if poses and _joined_pose(poses, base_map, start, carry.CARRY_MARGIN) is None:
        # None of the poses stands where the base gets: IK guesses from the places
        # of the goal's reach that the base gets to (once, at the wider margin).
        places = carry.joined_places(base_map, s.goal, start, carry.CARRY_MARGIN)
        poses += list(carried_poses(robot, s, places)) if len(places) else []
    args = (known, room, s, start, waist, base_map, events)
    planned = None
    for margins in ((TIMED_MARGIN, carry.CARRY_MARGIN), (TIGHT_MARGIN,)):
        found = _to_pose(poses, *args, margins) or _to_reach(*args, margins)
        if found is not None:
            return found
        if planned is None:  # the ways in joint space, planned once
            planned = list(_planned_poses(robot, s, [q for q in folding if _joined_pose(
                [pose_at(robot, q)], base_map, start, TIGHT_MARGIN) is not None]))
        found = _to_pose(planned, *args, margins, " and unfolded along a way planned "
                         "in joint space")
        if found is not None:
            return found
    return None, None


def _to_pose(poses, known, room: float, s: sc.Scenario, start, waist: float,
             base_map, events: list, margins, how: str = ""):
    """The first of `poses` (FinalPoses) a carried timed motion reaches the place
    of, at the first of `margins` (m) that has one, with its search; or None."""
    for margin in margins:
        final = _joined_pose(poses, base_map, start, margin)
        if final is None:
            continue
        plan = plan_to_reach(known, room, s.goal, start, waist, carried=True,
                             base_target=(*final.base, CARRIED_TARGET), margin=margin)
        plan.advance(CARRIED_PRESTART)
        if plan.motion is not None:
            events.append(PilotEvent(
                0.0, "final pose", f"obstacles hang above the base's way: a "
                f"collision-free pose by inverse kinematics, the base at "
                f"({final.base[0]:.2f}, {final.base[1]:.2f}), the arm carried "
                f"tucked on the way there{how}, {margin:.2f} m clear"))
            return final, plan
    return None


def _to_reach(known, room: float, s: sc.Scenario, start, waist: float, base_map,
              events: list, margins):
    """No final pose and a carried timed motion to the goal's reach, at the first
    of `margins` (m) that has one, with its search; or None."""
    slack = timed_slack(s.goal[2])
    for margin in margins:
        if carry.blocked(base_map, s.goal, start, margin, slack, waist):
            continue
        plan = plan_to_reach(known, room, s.goal, start, waist, carried=True,
                             margin=margin)
        plan.advance(CARRIED_PRESTART)
        if plan.motion is not None:
            events.append(PilotEvent(
                0.0, "carried", "obstacles hang above the base's way: the timed motion "
                f"planned with the arm tucked under them, {margin:.2f} m clear"))
            return None, plan
    return None
