"""The pilot's final pose for a confined goal (beyond the paper; paper 6: the
planner configures the reactive layer).

Where obstacles surround the goal (`confinement`), the pilot gets, before the
run, a collision-free final pose by inverse kinematics (`state.FinalPose`) and an
approach: a place for the base in front of it from which the base, driven
straight to the pose's place with the arm in the pose, sweeps only poses checked
clear. Its stages, each a pure transition as `stages.step`'s:

- TIMED (the timed motion to the approach): the arm pulled to the pose's joints
  (move-to-configuration), the goal's pull off.
- CONFIGURE: the base held at the approach, the arm unfolding to the pose once
  the base is within UNFOLD_NEAR of it, the
  repulsive fields scaled down; INSERT once the arm is within CONFIGURE_DONE
  and the base at its place, or when neither makes progress for `patience`.
- INSERT: the base driven straight to the pose's place, the arm held in the pose:
  the tip goes in along the corridor the checked poses prove clear. REACH at the
  place, or when the base makes no progress for `patience`.
- REACH: the goal's pull back on for the last centimetres, the base held;
  stalled, the final approach (stage FINAL, the base handed back to the schemas).

The velocity damper bounds every approach as always: the scaled fields do not
let anything touch.
"""

from __future__ import annotations

import dataclasses
import math

from mmdrake.pilot.state import (
    PilotState,
    Plans,
    Reading,
    Rules,
    Stage,
    Transition,
    passed,
)
from mmdrake.pilot.state import transition_to as _to

CONFIGURE_GAIN = 1.0  # (pseudo-torque): move-to-configuration's pull toward the pose
CONFIGURE_REPULSION = 0.1  # (factor): the repulsive fields near the confined goal
CONFIGURE_DONE = 0.05  # rad: the arm this near the pose's joints counts as there
PLACE_DONE = 0.02  # m: the base this near its place counts as there
UNFOLD_NEAR = 0.03  # m: the arm unfolds once the base is this near the approach
PLACE_PROGRESS = 0.005  # m: less progress of the base toward its place is none
INSERT_SPEED = 0.3  # m/s: the base's top speed from the approach to the pose's place
REACH_REPULSION = 0.1  # (factor): the repulsive fields in the last centimetres
FALLBACK_NEAR = 1.0  # m: the pose in reserve handed over with the base this near it
FALLBACK_WAIST = 1.5  # rad: the waist farther from the pose's at the motion's end: hand it
PATH_START = 0.15  # m: a pose with a planned path: handed with the base this near its start
VIA_DONE = 0.03  # m + rad: the robot this near a path's waypoint is pulled to the next

_HELD = dict(goal_scale=0.0, circulation_scale=0.0, repulsion_scale=CONFIGURE_REPULSION,
             configuration_gain=CONFIGURE_GAIN)
FINAL_POSE_SETTINGS = {
    Stage.TIMED: dict(goal_scale=0.0, configuration_gain=CONFIGURE_GAIN),
    Stage.CONFIGURE: _HELD, Stage.INSERT: _HELD,
    Stage.REACH: dict(circulation_scale=0.0, repulsion_scale=REACH_REPULSION)}


def place(stage: Stage, plans: Plans, via: int = 0) -> tuple[float, float] | None:
    """Where the base is held (CONFIGURE: the approach, or with a planned path its
    waypoint `via`; INSERT and REACH: the pose's place, the final pose's or the one
    in reserve), or None in any other stage."""
    pose = plans.final or plans.fallback
    if stage == Stage.CONFIGURE:
        return pose.waypoint(via)[0] if pose.path else pose.approach
    if stage in (Stage.INSERT, Stage.REACH):
        return pose.base
    return None


def fallback_start(s: PilotState, r: Reading, plans: Plans,
                   wound: bool = False) -> Transition | None:
    """Once, with a pose in reserve (`plans.fallback`) whose place is within
    FALLBACK_NEAR of the base: CONFIGURE with it (where the stalled reactive layer
    would unwind the waist, take a route or escape). `wound` (the timed motion
    done): only if the waist must turn the long way round to the goal's bearing
    (`Reading.detour`) and is more than FALLBACK_WAIST from the pose's, or the arm
    is tucked after a stall (`retuck`: the pose unfolds from there). A pose with
    a planned path (from the timed motion's end, the arm tucked): only when the
    timed motion is done (`wound`) with the base within PATH_START of its start."""
    pose = plans.fallback
    if pose is None or s.fallbacks or math.hypot(
            pose.base[0] - r.base[0], pose.base[1] - r.base[1]) > FALLBACK_NEAR:
        return None
    if pose.path:
        start = pose.waypoint(0)[0]
        if not wound or math.hypot(start[0] - r.base[0],
                                   start[1] - r.base[1]) > PATH_START:
            return None
        return configure_start(dataclasses.replace(s, fallbacks=1), r, "the timed "
                               "motion done: a collision-free pose in reserve among "
                               "obstacles, along a path planned in joint space")
    if wound and not s.retucked and (not r.detour
                                     or abs(r.waist - pose.arm[0]) <= FALLBACK_WAIST):
        return None
    why = (f"the waist {abs(r.waist - pose.arm[0]):.2f} rad from the pose's" if wound
           else f"no progress for the patience at {s.best:.2f} m from the goal")
    if wound and s.retucked:
        why = "the arm tucked after a stall of the timed motion"
    return configure_start(dataclasses.replace(s, fallbacks=1), r,
                           f"{why}: a collision-free pose in reserve among obstacles")


def configure_start(s: PilotState, r: Reading, why: str) -> Transition:
    return _to(s, r.time, "final pose", f"{why}: the arm pulled to the final pose's "
               f"joints, the base held at the approach, the goal's pull off, the "
               f"repulsive fields x{CONFIGURE_REPULSION:g}", stage=Stage.CONFIGURE,
               route_best=r.configuration_error + r.approach_offset, route_time=r.time)


def _follow(s: PilotState, r: Reading, rules: Rules, pose) -> Transition | None:
    """Along a planned path, before its last waypoint: the next waypoint once within
    VIA_DONE of this one; INSERT when no progress is made for `patience`."""
    if s.via >= len(pose.path) - 1:
        return None
    t = r.time
    if r.via_offset < VIA_DONE:
        return dataclasses.replace(s, via=s.via + 1, route_best=math.inf,
                                   route_time=t), ()
    if r.via_offset < s.route_best - rules.progress:
        return dataclasses.replace(s, route_best=r.via_offset, route_time=t), ()
    if passed(t - s.route_time, rules.patience):
        return _to(s, t, "insert", f"no progress along the planned path for "
                   f"{rules.patience:.1f} s at its waypoint {s.via} of "
                   f"{len(pose.path) - 1}: the base driven {r.final_offset:.2f} m "
                   "straight to the final pose's place, the arm held in the pose",
                   stage=Stage.INSERT, route_best=r.final_offset, route_time=t)
    return s, ()


def _configure(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    pose = plans.final or plans.fallback
    if pose.path and (along := _follow(s, r, rules, pose)) is not None:
        return along
    t = r.time
    left = r.configuration_error + r.approach_offset  # rad + m: what is left to do
    if left < s.route_best - rules.progress:
        s = dataclasses.replace(s, route_best=left, route_time=t)
    there = r.configuration_error < CONFIGURE_DONE and r.approach_offset < PLACE_DONE
    if there or passed(t - s.route_time, rules.patience):
        why = ("the arm in the final pose" if there else f"the arm made no progress "
               f"toward the final pose for {rules.patience:.1f} s, "
               f"{r.configuration_error:.2f} rad from it")
        return _to(s, t, "insert", f"{why}: the base driven {r.final_offset:.2f} m "
                   "straight to the final pose's place, the arm held in the pose",
                   stage=Stage.INSERT, route_best=r.final_offset, route_time=t)
    return s, ()


def _insert(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    t = r.time
    if r.final_offset < s.route_best - PLACE_PROGRESS:
        s = dataclasses.replace(s, route_best=r.final_offset, route_time=t)
    there = r.final_offset < PLACE_DONE
    if there or passed(t - s.route_time, rules.patience):
        why = ("the base at the final pose's place" if there else
               f"the base made no progress for {rules.patience:.1f} s, "
               f"{r.final_offset:.2f} m from the final pose's place")
        return _to(s, t, "reach", f"{why}: the goal's pull on, the repulsive fields "
                   f"x{REACH_REPULSION:g}", stage=Stage.REACH, best=math.inf,
                   best_time=t)
    return s, ()


def _reach(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    if not passed(r.time - s.best_time, rules.patience):
        return s, ()
    return _to(s, r.time, "final approach", f"no progress for {rules.patience:.1f} s "
               f"at {s.best:.2f} m from the goal from the final pose: the schemas take "
               "the base back", stage=Stage.FINAL, best_time=r.time)


FINAL_POSE_STAGES = {Stage.CONFIGURE: _configure, Stage.INSERT: _insert,
                     Stage.REACH: _reach}
