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
reach.
"""

from __future__ import annotations

from mmdrake.core.robot import BASE_RADIUS, REACH
from mmdrake.extensions.move_to_configuration import arm_target
from mmdrake.pilot.state import FinalPose
from mmdrake.sim import config as sc
from mmdrake.sim.carried import FINAL_CLEARANCE, folded
from mmdrake.sim.feasibility import ReachProblem, near_goal

FALLBACK_RADIUS = 0.15  # m: the pose's base this near the timed motion's end (each axis)
GOAL_EXTENT = REACH + BASE_RADIUS + 0.05  # m: obstacles this near the goal: a pose kept
FALLBACK_SEEDS = 2  # (count): IK seeds tried (a goal no pose reaches costs every solve)
FALLBACK_TRIES = 3  # (count): initial guesses solved from per seed


def fallback_pose(robot, s: sc.Scenario, known):
    """The function of the timed motion (or None) giving the pose in reserve (a
    state.FinalPose, its approach its place) or None: None too without obstacles
    within GOAL_EXTENT of the goal in the plane."""
    if not near_goal(known, s.goal, GOAL_EXTENT):
        return lambda motion: None

    def pose(motion) -> FinalPose | None:
        if motion is None:
            return None
        problem = ReachProblem(known, s.room.size)
        end = motion.states[-1, :2]
        idx = robot.q_index
        for seed in range(FALLBACK_SEEDS):
            q = problem.solve(s.goal, clearance=FINAL_CLEARANCE, seed=seed,
                              tries=FALLBACK_TRIES, bases=[end],
                              within=(*end, FALLBACK_RADIUS))
            if q is None:
                continue
            arm = arm_target(robot, q)
            if problem.unfolds(q, folded(arm), FINAL_CLEARANCE):
                base = (float(q[idx["base_x"]]), float(q[idx["base_y"]]))
                return FinalPose(base, tuple(arm.tolist()), base,
                                 tuple(folded(arm).tolist()))
        return None
    return pose
