"""The pilot as a state machine (paper section 6: the planner will "monitor the
progress of the vehicle, reconfigure parameters or schemas as necessary, and
terminate execution in case of failure").

`step` is the pilot's check: one pure function per stage takes the state and a
`Reading`, and returns the new state and the events of the transition, testing
its conditions in a fixed order (the first that holds wins). `schema_settings`
is what each stage does to the schemas. The rules:

- NOMINAL: at the start with `plan_first`, a route (the timed motion, else the
  navigator's), or PLANNING while the timed motion's search goes on. When the
  end effector makes no progress for `patience`: unwind a waist held at its
  limit with the goal's bearing past it (at most MAX_UNWINDS);
  else, within FINAL_RANGE of the goal, the final approach (the stall is the
  arm's: the repulsive fields balance the goal's pull); else a route; else the
  escapes.
- FINAL: stalled again, unwind, a route, or the escapes.
- UNWIND: ends once the waist points the arm at the goal's bearing; escapes when it
  does not come round in twice the patience.
- ROUTE (the navigator's) and TIMED (the timed motion): end at the goal's reach;
  when neither the route's progress nor the end effector's goes on for
  `patience`, ROUTE escapes and TIMED hands the base back to the schemas.
- PLANNING: the base held while the search goes on, PLAN_BUDGET units of work a
  check (counted, not timed: the same run every time); then TIMED, or NOMINAL
  without a motion or after PLAN_PATIENCE.
- TIMED and TUCKED hand the base to the schemas (YIELD) whenever a moving
  obstacle approaches within the avoid-moving-obstacle schema's horizon (its
  `threat`); YIELD resumes the timed motion from the state nearest the base once
  nothing has approached for RESUME_AFTER.
- With a final pose (a confined goal, `final_pose`): the timed motion ends at
  the pose's approach, then CONFIGURE, INSERT and REACH (`final_pose`). Through
  a gap between walls the timed motion goes on in TUCKED, the arm tucked (`tuck`).
- ESCAPING: back to NOMINAL once progress resumes; after FOLLOW_AFTER, boundary
  following; FOLLOWING: back to NOMINAL once progress resumes. Either gives up
  (FAILED) once the escapes have been on for `give_up_after` in all.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from mmdrake.pilot.final_pose import (
    FINAL_POSE_SETTINGS,
    FINAL_POSE_STAGES,
    configure_start,
    fallback_start,
)
from mmdrake.pilot.retuck import retuck_start, tuck_switch
from mmdrake.pilot.state import (
    PLAN_BUDGET,
    PilotState,
    Plans,
    Reading,
    Rules,
    Stage,
    Transition,
    passed,
)
from mmdrake.pilot.state import transition_to as _to
from mmdrake.pilot.tracking import nearest_state

FINAL_RANGE = 0.25  # m: a stall nearer the goal than this starts the final approach
FINAL_REPULSION = 0.1  # (factor): the repulsive fields' scale in the final approach
MAX_UNWINDS = 2  # (count): unwindings of the waist a run
MAX_ROUTES = 3  # (count): routes a run
ROUTE_MIN = 0.3  # m: no route whose penalised cost-to-go is less (it ends where it began)
ROUTE_PROGRESS = 0.05  # m: a smaller fall of the route's cost-to-go is no progress
ROUTE_LOOKAHEAD = 1.0  # m: how far down the route the navigator's waypoint is
ROUTE_GAIN = 1.0  # (pseudo-force): the move-to-waypoint schema's gain on a route
ROUTE_GOAL_SCALE = 0.2  # (factor): the goal's pull on a route
ESCAPE_NOISE = 1.0  # (gain): noise added while escaping
ESCAPE_AVOID_PAST = 1.0  # (gain): avoid-past added while escaping or following
FOLLOW_AFTER = 4.0  # s: escaping this long without progress, follow the boundary
FOLLOW_GOAL_SCALE = 0.3  # (factor): the goal's pull while following the boundary
FOLLOW_CIRCULATION = 3.0  # (factor): the circulation while following the boundary
PLAN_PATIENCE = 3.0  # s: the base held this long at most while the timed motion is searched
RESUME_AFTER = 0.5  # s: nothing approaching this long, a yielded timed motion resumes

@dataclasses.dataclass(frozen=True)
class SchemaSettings:
    """What a stage does to the schemas: the pilot's outputs of the same names
    (the waypoint's gain is its `waypoint` output's third entry)."""

    noise_gain: float = 0.0
    avoid_past_gain: float = 0.0
    goal_scale: float = 1.0
    circulation_scale: float = 1.0
    repulsion_scale: float = 1.0
    unwind: float = 0.0
    waypoint_gain: float = 0.0
    configuration_gain: float = 0.0


def schema_settings(stage: Stage, final: bool = False) -> SchemaSettings:
    """Noise and avoid-past while escaping; avoid-past, the goal's pull cut and
    the circulation raised while following the boundary (a reactive bug
    algorithm); the waypoint's pull and the goal's cut on a route; the repulsive
    fields scaled in the final approach; the waist's unwinding switched on; with a
    final pose (`final`), the timed motion and the stages of `final_pose`'s."""
    if (final and stage in (Stage.TIMED, Stage.YIELD)) or stage == Stage.TUCKED:
        return SchemaSettings(**FINAL_POSE_SETTINGS[Stage.TIMED])
    if stage == Stage.ESCAPING:
        return SchemaSettings(noise_gain=ESCAPE_NOISE, avoid_past_gain=ESCAPE_AVOID_PAST)
    if stage == Stage.FOLLOWING:
        return SchemaSettings(avoid_past_gain=ESCAPE_AVOID_PAST,
                              goal_scale=FOLLOW_GOAL_SCALE,
                              circulation_scale=FOLLOW_CIRCULATION)
    if stage == Stage.ROUTE:
        return SchemaSettings(goal_scale=ROUTE_GOAL_SCALE, waypoint_gain=ROUTE_GAIN)
    if stage == Stage.FINAL:
        return SchemaSettings(repulsion_scale=FINAL_REPULSION)
    if stage == Stage.UNWIND:
        return SchemaSettings(unwind=1.0)
    if stage in FINAL_POSE_SETTINGS and stage != Stage.TIMED:
        return SchemaSettings(**FINAL_POSE_SETTINGS[stage])
    return SchemaSettings()


def aim(state: PilotState, t: float, period: float) -> tuple[float, float]:
    """Where the waypoint output is at time t: from where it was when the waypoint
    last moved, gliding after it with the check period's time constant (a step
    would reach the wheels as a one-step full-rate steering command)."""
    k = math.exp(-(t - state.glide_time) / period)
    return (state.waypoint_x + k * (state.glide_x - state.waypoint_x),
            state.waypoint_y + k * (state.glide_y - state.waypoint_y))


def step(state: PilotState, reading: Reading, rules: Rules, plans: Plans) -> Transition:
    """The pilot's check: the progress noted, then the stage's transition; the
    time with the escapes on grows by the check period while they are on."""
    plans.work(_check(reading, rules), state.stage)
    if state.stage == Stage.FAILED:
        return state, ()
    if reading.goal_distance < state.best - rules.progress:
        state = dataclasses.replace(state, best=reading.goal_distance,
                                    best_time=reading.time)
    new, events = _BY_STAGE[state.stage](state, reading, rules, plans)
    if new.stage in (Stage.ESCAPING, Stage.FOLLOWING):
        new = dataclasses.replace(new, escaped=new.escaped + rules.check_period)
    return new, events


def _check(r: Reading, rules: Rules) -> int:
    """The check's number: 0 at the start."""
    return round(r.time / rules.check_period)


def _stalled(s: PilotState, r: Reading, rules: Rules) -> bool:
    return passed(r.time - s.best_time, rules.patience)


def _nominal(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    if r.time == 0.0 and rules.plan_first:
        return _start_route(s, r, rules, plans) or (s, ())
    if not _stalled(s, r, rules):
        return s, ()
    if (to := _start_unwind(s, r, rules)) is not None:
        return fallback_start(s, r, plans) or to
    if s.best < FINAL_RANGE:
        return _to(s, r.time, "final approach",
                   f"no progress for {rules.patience:.1f} s at {s.best:.2f} m from the "
                   f"goal: repulsive fields x{FINAL_REPULSION:g}, the damper keeps the "
                   "clearance", stage=Stage.FINAL, best_time=r.time)
    return (fallback_start(s, r, plans) or _start_route(s, r, rules, plans)
            or _stall_escape(s, r))


def _final(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    if not _stalled(s, r, rules):
        return s, ()
    return (fallback_start(s, r, plans) or _start_unwind(s, r, rules)
            or _start_route(s, r, rules, plans) or _stall_escape(s, r))


def _stall_escape(s: PilotState, r: Reading) -> Transition:
    return _escape(s, r.time, f"no progress for {r.time - s.best_time:.1f} s at "
                   f"{s.best:.2f} m from the goal: noise and avoid-past on")


def _escape(s: PilotState, t: float, reason: str) -> Transition:
    return _to(s, t, "escapes on", reason, stage=Stage.ESCAPING, escape_best=s.best,
               escape_start=t)


def _start_unwind(s: PilotState, r: Reading, rules: Rules) -> Transition | None:
    """Move-to-goal's unwinding (paper 4.1's turret), when the waist is held at its
    limit with the goal's bearing past it."""
    if not (s.unwinds < MAX_UNWINDS and abs(r.waist) >= rules.waist_pinned
            and r.detour):
        return None
    return _to(s, r.time, "unwind", f"no progress for {rules.patience:.1f} s, the waist "
               "held at its limit with the goal's bearing past it: the waist turns the "
               "long way round", stage=Stage.UNWIND, route_time=r.time,
               unwinds=s.unwinds + 1)


def _unwind(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    if not r.detour:
        return _to(s, r.time, "unwound", "the waist points the arm at the goal's "
                   "bearing", stage=Stage.NOMINAL, best=math.inf, best_time=r.time)
    if passed(r.time - s.route_time, 2.0 * rules.patience):
        return _escape(s, r.time, f"the waist did not come round in "
                       f"{2.0 * rules.patience:.1f} s: noise and avoid-past on")
    return s, ()


def _start_route(s: PilotState, r: Reading, rules: Rules, plans: Plans
                 ) -> Transition | None:
    """A route, if routes are left and one exists: at the start the timed motion,
    else the navigator's, when it is long enough to matter (ROUTE_MIN)."""
    if s.routes >= MAX_ROUTES:
        return None
    t = r.time
    if t == 0.0 and plans.planning_at(0):
        return _to(s, t, "planning", f"the timed motion's search goes on after the start, "
                   f"{PLAN_BUDGET} units of work a check, the base held meanwhile (at "
                   f"most {PLAN_PATIENCE:.1f} s)", stage=Stage.PLANNING, route_time=t)
    if t == 0.0 and (to := _timed_start(s, t, plans, "planned before the start")):
        return to
    if t == 0.0 and plans.final is not None:
        return configure_start(s, r, "the base at its final pose's approach")
    return _navigator_route(s, r, rules, plans)


def _timed_start(s: PilotState, t: float, plans: Plans, when: str) -> Transition | None:
    """The timed motion driven from its start, if one was found long enough to matter."""
    if plans.motion is None or not plans.arc[-1] >= max(ROUTE_MIN, 1e-9):
        return None
    length = plans.arc[-1]
    return _to(s, t, "route", f"{when}: a timed motion of the base, "
               f"{plans.motion.duration:.2f} s and {length:.2f} m to the goal's reach, "
               "driven along while the schemas move the arm", stage=Stage.TIMED,
               routes=s.routes + 1, route_best=float(length), route_time=t, index=0)


def _navigator_route(s: PilotState, r: Reading, rules: Rules, plans: Plans
                     ) -> Transition | None:
    """The navigator's route from the base, once its cost-to-go is done."""
    t = r.time
    nav = plans.navigator(_check(r, rules))
    if nav is None:
        return None
    bx, by = r.base
    cost = nav.cost_at(bx, by)
    waypoint = nav.waypoint(bx, by, ROUTE_LOOKAHEAD)
    if not np.isfinite(cost) or cost <= 0.0 or cost < ROUTE_MIN or waypoint is None:
        return None
    why = ("planned before the start" if t == 0.0 else
           f"no progress for {rules.patience:.1f} s at {s.best:.2f} m from the goal")
    wx, wy = float(waypoint[0]), float(waypoint[1])
    return _to(s, t, "route", f"{why}: following a planned route, {cost:.1f} m "
               "(penalised) to the goal's reach", stage=Stage.ROUTE,
               routes=s.routes + 1, route_best=cost, route_time=t, waypoint_x=wx,
               waypoint_y=wy, glide_x=wx, glide_y=wy, glide_time=t)


def _route_stalled(s: PilotState, r: Reading, rules: Rules) -> bool:
    """Neither the route's progress nor the end effector's for `patience` (the arm
    may be finishing the reach from where the base stands)."""
    return (passed(r.time - s.route_time, rules.patience)
            and passed(r.time - s.best_time, rules.patience))


def _route(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    """The navigator's route: the waypoint moves along; done at the goal's reach."""
    t = r.time
    nav = plans.navigator(_check(r, rules))
    bx, by = r.base
    cost = nav.cost_at(bx, by)
    if cost < s.route_best - ROUTE_PROGRESS:
        s = dataclasses.replace(s, route_best=cost, route_time=t)
    waypoint = nav.waypoint(bx, by, ROUTE_LOOKAHEAD)
    if cost == 0.0 or waypoint is None:
        return _to(s, t, "route done", "the base is within the arm's reach of the goal"
                   if cost == 0.0 else "the base left the planned routes",
                   stage=Stage.NOMINAL, best=math.inf, best_time=t)
    if _route_stalled(s, r, rules):
        return _escape(s, t, f"no progress along the route, nor of the end effector "
                       f"toward the goal, for {rules.patience:.1f} s: noise and "
                       "avoid-past on")
    gx, gy = aim(s, t, rules.check_period)
    return dataclasses.replace(s, glide_x=gx, glide_y=gy, waypoint_x=float(waypoint[0]),
                               waypoint_y=float(waypoint[1]), glide_time=t), ()


def _timed(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    """The timed motion: done within the arm's reach (less the slack) or at its end;
    the base handed back to the schemas on a stall (an arm on an obstacle stops it)."""
    t = r.time
    if r.threat > 0.0:
        return _to(s, t, "yield", f"a moving obstacle approaches (threat "
                   f"{r.threat:.2f}): the timed motion paused, the schemas take the "
                   "base", stage=Stage.YIELD, route_time=t)
    bx, by = r.base
    i = nearest_state(plans.motion, s.index, bx, by)
    s = dataclasses.replace(s, index=i)
    remaining = plans.arc[-1] - plans.arc[i]
    if plans.final is not None and (r.approach_offset <= 1.5 * plans.final.radius
                                    or i >= len(plans.arc) - 1):
        return configure_start(s, r, "the timed motion brought the base to the final "
                               "pose's approach")
    if (math.hypot(plans.goal[0] - bx, plans.goal[1] - by) <= plans.reach
            or i >= len(plans.arc) - 1):
        return fallback_start(s, r, plans, wound=True) or _to(
            s, t, "route done", "the timed motion brought the base within the arm's "
            "reach of the goal", stage=Stage.NOMINAL, best=math.inf, best_time=t)
    if remaining < s.route_best - ROUTE_PROGRESS:
        s = dataclasses.replace(s, route_best=float(remaining), route_time=t)
    if _route_stalled(s, r, rules) and plans.final is not None:
        return configure_start(s, r, f"no progress along the timed motion for "
                               f"{rules.patience:.1f} s, {remaining:.2f} m short")
    if _route_stalled(s, r, rules):
        return fallback_start(s, r, plans, wound=True) or retuck_start(
            s, t, float(remaining)) or _to(
            s, t, "route stalled", f"no progress along the timed motion, nor of the end "
            f"effector toward the goal, for {rules.patience:.1f} s: the schemas take "
            f"the base back, {remaining:.2f} m short of its end", stage=Stage.NOMINAL,
            best=math.inf, best_time=t)
    return tuck_switch(s, t, plans)


def _yield(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    """The timed motion paused while moving obstacles approach (`route_time`: when
    one last did); resumed, from the state nearest the base, after RESUME_AFTER
    without."""
    t = r.time
    if r.threat > 0.0:
        return dataclasses.replace(s, route_time=t), ()
    if not passed(t - s.route_time, RESUME_AFTER):
        return s, ()
    bx, by = r.base
    i = nearest_state(plans.motion, s.index, bx, by)
    return _to(s, t, "resume", f"nothing approaching for {RESUME_AFTER:.1f} s: the "
               f"timed motion resumed, {plans.arc[-1] - plans.arc[i]:.2f} m to its end",
               stage=Stage.TIMED, index=i, route_time=t, best_time=t)


def _planning(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    """The base held while the timed motion's search goes on (Plans.work gives it
    its budget at each check): driven once found, else handed to the schemas,
    also when the search takes longer than PLAN_PATIENCE."""
    t = r.time
    if plans.planning_at(_check(r, rules)):
        if not passed(t - s.route_time, PLAN_PATIENCE):
            return s, ()
        if plans.final is not None:
            return configure_start(s, r, f"no timed motion found in "
                                   f"{PLAN_PATIENCE:.1f} s")
        return _to(s, t, "planning stopped", f"no timed motion found in "
                   f"{PLAN_PATIENCE:.1f} s: the schemas drive the base",
                   stage=Stage.NOMINAL, best=math.inf, best_time=t)
    to = _timed_start(s, t, plans, f"planned in {t - s.route_time:.1f} s after the start")
    if to is None and plans.final is not None:
        return configure_start(s, r, "no timed motion to the final pose's approach")
    return to or _to(s, t, "planning done", "no timed motion to the goal's reach: the "
                     "schemas drive the base", stage=Stage.NOMINAL, best=math.inf,
                     best_time=t)


def _resume_by(s: PilotState, rules: Rules) -> float:
    """The progress that ends the escapes: `resume`, or half the distance the
    escapes started from when that is less (near the goal)."""
    return min(rules.resume, 0.5 * s.escape_best)


def _escapes_off(s: PilotState, r: Reading, rules: Rules) -> Transition | None:
    if s.best < s.escape_best - _resume_by(s, rules):
        return _to(s, r.time, "escapes off", f"progress resumed: {s.best:.2f} m to the "
                   "goal", stage=Stage.NOMINAL, best_time=r.time)
    return None


def _give_up(s: PilotState, r: Reading, rules: Rules) -> Transition:
    if passed(s.escaped, rules.give_up_after):
        return _to(s, r.time, "gave up", f"escapes on for {s.escaped:.1f} s in all, the "
                   f"last {r.time - s.escape_start:.1f} s without "
                   f"{_resume_by(s, rules):.2f} m of progress; {s.best:.2f} m from the "
                   "goal", stage=Stage.FAILED)
    return s, ()


def _escaping(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    if (to := _escapes_off(s, r, rules)) is not None:
        return to
    if passed(r.time - s.escape_start, FOLLOW_AFTER):
        return _to(s, r.time, "follow boundary", f"still no progress after "
                   f"{FOLLOW_AFTER:.1f} s of noise: goal pull x{FOLLOW_GOAL_SCALE:g}, "
                   f"circulation x{FOLLOW_CIRCULATION:g}", stage=Stage.FOLLOWING)
    return _give_up(s, r, rules)


def _following(s: PilotState, r: Reading, rules: Rules, plans: Plans) -> Transition:
    return _escapes_off(s, r, rules) or _give_up(s, r, rules)


_BY_STAGE = {Stage.NOMINAL: _nominal, Stage.FINAL: _final, Stage.UNWIND: _unwind,
             Stage.ROUTE: _route, Stage.TIMED: _timed, Stage.TUCKED: _timed,
             Stage.YIELD: _yield,
             Stage.ESCAPING: _escaping,
             Stage.FOLLOWING: _following, Stage.PLANNING: _planning,
             **FINAL_POSE_STAGES}
