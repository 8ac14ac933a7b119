"""A final pose held in reserve for a goal among obstacles (beyond the paper;
paper 6: the planner will "reconfigure parameters or schemas as necessary").

Where obstacles stand within the robot's extent of the goal, the pilot gets,
before the run, a collision-free pose by inverse kinematics whose base is within
FALLBACK_RADIUS of where its timed motion ends and whose arm unfolds clear there
from its carry pose (`ReachProblem.unfolds`). The reactive layer reaches on as
before; only if it stalls near the goal where it would unwind the waist, take a
route or escape, the pilot hands the arm that pose, once (`final_pose.
fallback_start`): the arm goes to the pose's joints by the straight way in joint
space, so the waist never winds against its limit, then the goal's pull ends the
reach. Where no pose unfolds straight but the timed motion ends with the arm
tucked (a span of `tuck_spans` holds its end), a way in joint space from there
to one of the poses is planned (`joint_path`), and the pose, with its path, is
handed over as the timed motion ends.
"""

from __future__ import annotations

from mmdrake.core.robot import BASE_RADIUS, REACH
from mmdrake.extensions.move_to_configuration import arm_target
from mmdrake.pilot.state import FinalPose
from mmdrake.pilot.tuck import span_at
from mmdrake.sim import config as sc
from mmdrake.sim.carried import FINAL_CLEARANCE, folded, pose_at
from mmdrake.sim.feasibility import ReachProblem, near_goal
from mmdrake.sim.joint_path import plan_path

FALLBACK_RADIUS = 0.15  # m: the pose's base this near the timed motion's end (each axis)
GOAL_EXTENT = REACH + BASE_RADIUS + 0.05  # m: obstacles this near the goal: a pose kept
FALLBACK_SEEDS = 2  # (count): IK seeds tried (a goal no pose reaches costs every solve)
FALLBACK_TRIES = 3  # (count): initial guesses solved from per seed


def fallback_pose(robot, s: sc.Scenario, known, tuck_spans=None):
    """The function of the timed motion (or None) giving the pose in reserve (a
    state.FinalPose, its approach its place, with a planned path where none
    unfolds straight) or None: None too without obstacles within GOAL_EXTENT of
    the goal in the plane. `tuck_spans`: the function of the motion giving its
    spans with the arm tucked (`carry.tuck_spans`), or None."""
    if not near_goal(known, s.goal, GOAL_EXTENT):
        return lambda motion: None

    def pose(motion) -> FinalPose | None:
        if motion is None:
            return None
        problem = ReachProblem(known, s.room.size)
        end = motion.states[-1, :2]
        solved = []
        for seed in range(FALLBACK_SEEDS):
            q = problem.solve(s.goal, clearance=FINAL_CLEARANCE, seed=seed,
                              tries=FALLBACK_TRIES, bases=[end],
                              within=(*end, FALLBACK_RADIUS))
            if q is None:
                continue
            arm = arm_target(robot, q)
            if problem.unfolds(q, folded(arm), FINAL_CLEARANCE):
                return pose_at(robot, q)
            solved.append(q)
        span = (None if tuck_spans is None or not solved
                else span_at(tuck_spans(motion), float(motion.arc[-1])))
        return None if span is None else _planned(robot, problem, solved, end, span[2])
    return pose


def _planned(robot, problem, solved, end, waist: float) -> FinalPose | None:
    """The first of the poses `solved` a way in joint space joins to the robot at
    the timed motion's `end` (x, y), the arm tucked, the waist at `waist`."""
    idx = robot.q_index
    for q in solved:
        start = q.copy()
        start[[idx["base_x"], idx["base_y"]]] = end
        start[robot.arm_q[:-1]] = 0.0
        start[idx["waist"]] = waist
        path = plan_path(problem, start, q, FINAL_CLEARANCE)
        if path is not None:
            cols = [idx["base_x"], idx["base_y"], *robot.arm_q]
            return pose_at(robot, q, tuple(tuple(p[cols].tolist()) for p in path))
    return None
