"""The pilot (paper section 6, future work): a supervisor over the reactive layer.

"Given a task to be achieved, the planner will select the type of damping functions
to be used as well as their parameterization ... monitor the progress of the
vehicle, reconfigure parameters or schemas as necessary, and terminate execution in
case of failure." Here:

- `select_damping` picks the damping functions for a task before the run, when the
  scenario does not give them: damping set so that the drive runs at its top
  speed and the arm reaches out as the base nears the goal (`fast_damping`),
  chosen on the success suite over the paper's equal damping and its figure-2
  functions, both of which reach the goal later (see the README's measurements).
- `Pilot`, a LeafSystem in the diagram, watches the end effector's progress toward
  the goal. When it stalls for `patience` seconds with the waist held at its limit
  and the goal's bearing past it, it has the waist turn the long way round
  (move-to-goal's unwinding, at most `max_unwinds` times a run; the arm points the
  opposite way to the waist while it leans back over the top, which the bearing
  check counts). Within `final_range` of the goal,
  the stall is the arm's, not the base's: the goal is beside an obstacle or low by
  the base, and the repulsive fields (obstacles, self, joint limits) balance the
  goal's constant pull. It then makes a final approach: the fields are scaled by
  `final_repulsion`, and the velocity damper and the integrator's joint limits,
  which bound the motion rather than push it, keep the robot off contact. Farther
  out the base is caught among obstacles: the pilot asks the navigator for a route
  (`navigator.Navigator`, on the scenario's obstacle map) and hands its waypoints
  to the move-to-waypoint schema, the goal's pull cut to `route_goal_scale`, until
  the base is within the arm's reach of the goal (at most `max_routes` routes a
  run, none whose penalised cost-to-go is below `route_min`: a base that near the
  goal's reach is not what holds the arm back, and such routes only end where they
  began). When there is no route, or the final approach or the route stalls too
  (a route stalls when neither its cost-to-go nor the end effector's distance to
  the goal falls: the arm may be finishing the reach from where the base stands),
  it switches the escape schemas on (noise and avoid-past, paper 2.3); if that
  does not get it going within `follow_after` seconds it follows the obstacles'
  boundary (the goal's pull cut to `follow_goal_scale`, circulation raised by
  `follow_circulation`, or set to it when the scenario has it off, its sense held:
  the reactive form of a bug algorithm, which gets out of pockets; a factor of 1
  or less only scales the circulation, neither switching it on nor holding its
  sense, which leaves the goal's cut alone); it goes back
  to nominal once progress resumes, and once the escapes have been on for
  `give_up_after` seconds in all, ends the run as failed instead of letting it run
  to the time limit.
  Every decision is an event with its time, for the run report and the recording.
- Before the start (`plan_first`, with `first_route: timed`), the pilot plans a
  timed motion of the base to within the arm's reach of the goal
  (`motion_plan.plan_base_motion`: the synchro-drive's speed and steering limits,
  clear of every obstacle the base or the arm carried over it meets) and drives
  the base along it (output `base_command`, which MoveRobot puts in place of the
  base's share of the pseudo-forces), while the schemas move the arm: the goal's
  pull reaches out, the repulsive fields keep the arm off obstacles and off the
  base, and the velocity damper still bounds everything. The reactive layer
  takes the base back at the end of the motion, or when the motion makes no
  progress for `patience` (a stall the pilot then handles as above). A reactive
  base goes where the fields balance, round each obstacle as it meets it; the
  planned one takes the way a synchro-drive drives fastest (measured in the
  README: at K = 3 the median time to goal fell from 1.78-1.85 to 1.46-1.53 times
  its lower bound).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.robot import (
    MIN_CONTACT_FREE_GOAL_HEIGHT,
    RobotModel,
    arm_reach,
    fold_line_angle,
    horizontal_reach,
)
from mmdrake.extensions.unwind import waist_detour
from mmdrake.pilot.motion_plan import TimedMotion
from mmdrake.pilot.navigator import Navigator
from mmdrake.sim import config as sc

NOMINAL, ESCAPING, FOLLOWING, FAILED, FINAL, ROUTE, UNWIND = (
    0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def fast_damping() -> dict[str, PiecewiseLinear]:
    """Damping for speed: steer 0.5, drive 0.4; arm joints 0.3 within 1.5 m of the
    goal, rising to 0.6 at 2.5 m and beyond.

    With the unit goal pull the drive's pseudo-force gives 2.5 m/s, so the base
    runs at its 1.22 m/s limit, and near the goal the arm joints move three times
    faster than with unit damping, finishing their reach while the base travels.
    Far from it they move at half that (figure 2's shape, paper 4.4: arm damping
    falls as the goal nears, so the arm preshapes as the base arrives), which
    keeps an arm from reaching out across the obstacles a planned motion carries
    the base past. Measured at K = 3 against a constant 0.3, on 100 scenes:
    median time to goal 1.53 against 1.59 of its lower bound (floor family; on the
    first 50 alone the two are even) and one held-out scene fewer lost (see the
    README).
    """
    arm = PiecewiseLinear([1.5, 2.5], [0.3, 0.6])
    return {"steer": PiecewiseLinear([], [0.5]), "drive": PiecewiseLinear([], [0.4]),
            "waist": arm, "shoulder": arm, "elbow": arm, "wrist_tilt": arm,
            "wrist_twist": arm}


def select_damping(s: sc.Scenario):
    """(damping functions by rate or None to keep the scenario's, reason).

    Damping equal to the schema's defaults counts as not given (the typed loader
    does not keep which keys a file wrote); `pilot.choose_damping: false` keeps it.
    """
    if s.controller.damping != sc.DampingConfig():
        return None, "scenario damping kept: given explicitly"
    return fast_damping(), ("fast damping: the drive at its top speed, the arm "
                            "reaching out as the base nears the goal")


_TRACK_STEER_GAIN = 5.0   # 1/s: the wheels onto the timed motion's wheel angle
_TRACK_OFFSET_GAIN = 2.0  # 1/m: the base back onto the timed motion's line


def timed_slack(config: sc.PilotConfig, goal_height: float) -> float:
    """How far inside the arm's reach the timed motion ends (m): `timed_slack` for
    goals 0.6 m high and up, rising linearly to `timed_low_slack` at the lowest
    height the arm reaches clear of the base. Near it the arm reaches the goal only
    steeply down, in few poses; a base stopped at the edge of the reach left it
    pinned against an obstacle beside the goal in 3 of 94 held-out floor K = 3
    scenes (see the README)."""
    low = (0.6 - goal_height) / (0.6 - MIN_CONTACT_FREE_GOAL_HEIGHT)
    return config.timed_slack + (config.timed_low_slack - config.timed_slack) * min(
        max(low, 0.0), 1.0)


def _passed(elapsed: float, span: float) -> bool:
    """elapsed >= span, for times that are sums and multiples of the check period
    in floating point (1.5 s can come out as 1.4999999999999)."""
    return elapsed >= span - 1e-9


@dataclasses.dataclass
class PilotEvent:
    """One decision of the pilot."""

    time: float
    action: str
    reason: str


class Pilot(LeafSystem):
    """Watches progress and reconfigures the schemas (see the module docstring).

    Inputs `goal_distance` (1), the end effector's distance to the goal, and
    `position` (nq).
    Output `escape` (6): extra gain for noise, extra gain for avoid-past, scale of
    the goal's pull, scale of circulation, scale of the repulsive fields, and the
    waist's unwinding switch.
    Output `waypoint` (3): x, y and gain for the move-to-waypoint schema (gain 0
    except while a route is followed). The navigator's waypoint moves at each
    check; the output glides after it (first order, time constant the check
    period), so the base's pull turns smoothly: a step would reach the wheels as a
    one-step full-rate steering command (MoveRobot's feed-forward of the line's
    turn).
    Output `failed` (1): 1 once the pilot has given up.
    Output `route_heading` (3): x, y of the navigator's waypoint from the base's
    position and 1, or zeros without a navigator or a route (built on the first
    evaluation: the avoid schema asks for it only when it chooses its circulation's
    sense).
    Output `base_command` (3): steering rate, drive speed and 1 while the timed
    motion is driven (MoveRobot's input of the same name), else zeros.
    State (`_S` names the entries): the stage; the best goal distance and its time;
    the best distance and the time when the escapes went on; the time spent
    escaping in all; the best route cost-to-go and its time; the routes started;
    the waypoint; the unwindings started; where the waypoint output was when the
    waypoint last moved, and when; whether the timed motion is being driven, and
    its state last found nearest the base. While escaping, only progress of
    `resume_progress` counts (noise alone makes small gains), or of half the
    distance the escapes started from, when nearer the goal; a run that has spent
    `give_up_after` seconds with the escapes on ends (the final approach does not
    count: it may be closing in slowly, and when it stalls the escapes come next).
    """

    _S = {name: i for i, name in enumerate((
        "stage", "best", "best_time", "escape_best", "escape_start", "escaped",
        "route_best", "route_time", "routes", "wx", "wy", "unwinds", "px", "py",
        "wt", "timed", "ti"))}

    def __init__(self, config: sc.PilotConfig, robot: RobotModel, goal, *,
                 navigator: Callable[[], Navigator | None] | None = None,
                 motion_plan: Callable[[], TimedMotion | None] | None = None,
                 waist_margin: float = 0.35, progress: float = 0.01,
                 check_period: float = 0.1, resume_progress: float = 0.25):
        super().__init__()
        self._config = config
        self._goal = np.asarray(goal, dtype=float)
        self._i_waist = robot.q_index["waist"]
        self._i_bend = [robot.q_index[n] for n in ("shoulder", "elbow", "wrist_tilt")]
        self._waist_limit = float(robot.q_upper[self._i_waist])
        self._waist_pinned = self._waist_limit - float(waist_margin)
        self._progress = float(progress)
        self._resume = float(resume_progress)
        self._make_navigator = navigator
        self._navigator = None
        self._make_motion = motion_plan
        self._motion = None
        self._arc = None
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        x0 = np.zeros(len(self._S))
        x0[[self._S["best"], self._S["escape_best"], self._S["route_best"]]] = np.inf
        self._state = self.DeclareDiscreteState(x0)
        self._check_period = float(check_period)
        self._distance_port = self.DeclareVectorInputPort("goal_distance", 1)
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self.DeclarePeriodicDiscreteUpdateEvent(check_period, 0.0, self._update)
        self.DeclareVectorOutputPort("escape", BasicVector(6), self._calc_escape,
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("waypoint", BasicVector(3), self._calc_waypoint,
                                     {self.xd_ticket(), self.time_ticket()})
        self.DeclareVectorOutputPort("base_command", BasicVector(3),
                                     self._calc_base_command,
                                     {self.xd_ticket(), self._position_port.ticket()})
        self.DeclareVectorOutputPort("failed", BasicVector(1), self._calc_failed,
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("route_heading", BasicVector(3),
                                     self._calc_route_heading,
                                     {self._position_port.ticket()})
        self.initial_events: list[PilotEvent] = []
        self.reset()

    def reset(self):
        """Forgets the run's events, keeping those decided before it (damping)."""
        self.events: list[PilotEvent] = list(self.initial_events)

    def log(self, time: float, action: str, reason: str):
        self.events.append(PilotEvent(float(time), action, reason))

    def navigator(self) -> Navigator | None:
        """The route planner, built the first time a route is asked for."""
        if self._navigator is None and self._make_navigator is not None:
            self._navigator = self._make_navigator()
            self._make_navigator = None
        return self._navigator

    @property
    def planned_motion(self) -> TimedMotion | None:
        """The timed motion if it has been planned (for the recording), else None."""
        return self._motion

    def timed_motion(self) -> TimedMotion | None:
        """The base's timed motion to the goal's reach, planned the first time it is
        asked for (None without a planner or when there is no such motion)."""
        if self._motion is None and self._make_motion is not None:
            self._motion = self._make_motion()
            self._make_motion = None
            if self._motion is not None:
                self._arc = self._motion.arc
        return self._motion

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        S = self._S
        t = context.get_time()
        d = self._distance_port.Eval(context)[0]
        cfg = self._config
        stage = x[S["stage"]]
        if stage == FAILED:
            return
        if d < x[S["best"]] - self._progress:
            x[S["best"]], x[S["best_time"]] = d, t
        best = x[S["best"]]
        stalled = _passed(t - x[S["best_time"]], cfg.patience)
        if stage == NOMINAL and t == 0.0 and cfg.plan_first:
            self._start_route(context, x, t)
        elif stage == ROUTE:
            self._follow_route(context, x, t)
        elif stage == UNWIND:
            if not self._waist_detour(context):
                x[S["stage"]], x[S["best"]], x[S["best_time"]] = NOMINAL, np.inf, t
                self.log(t, "unwound", "the waist points the arm at the goal's bearing")
            elif _passed(t - x[S["route_time"]], 2.0 * cfg.patience):
                self._escape(x, t, f"the waist did not come round in "
                             f"{2.0 * cfg.patience:.1f} s: noise and avoid-past on")
        elif (stage in (NOMINAL, FINAL) and stalled
              and x[S["unwinds"]] < cfg.max_unwinds
              and abs(self._position_port.Eval(context)[self._i_waist])
              >= self._waist_pinned and self._waist_detour(context)):
            x[S["stage"]], x[S["route_time"]] = UNWIND, t
            x[S["unwinds"]] += 1
            self.log(t, "unwind", f"no progress for {cfg.patience:.1f} s, the waist "
                     "held at its limit with the goal's bearing past it: the waist "
                     "turns the long way round")
        elif stage == NOMINAL and stalled and best < cfg.final_range:
            x[S["stage"]], x[S["best_time"]] = FINAL, t
            self.log(t, "final approach", f"no progress for {cfg.patience:.1f} s at "
                     f"{best:.2f} m from the goal: repulsive fields "
                     f"x{cfg.final_repulsion:g}, the damper keeps the clearance")
        elif stage in (NOMINAL, FINAL) and stalled and self._start_route(context, x, t):
            pass
        elif stage in (NOMINAL, FINAL) and stalled:
            self._escape(x, t, f"no progress for {t - x[S['best_time']]:.1f} s at "
                         f"{best:.2f} m from the goal: noise and avoid-past on")
        elif (stage in (ESCAPING, FOLLOWING)
              and best < x[S["escape_best"]] - self._resume_by(x)):
            x[S["stage"]], x[S["best_time"]] = NOMINAL, t
            self.log(t, "escapes off", f"progress resumed: {best:.2f} m to the goal")
        elif stage == ESCAPING and _passed(t - x[S["escape_start"]], cfg.follow_after):
            x[S["stage"]] = FOLLOWING
            self.log(t, "follow boundary", f"still no progress after {cfg.follow_after:.1f}"
                     f" s of noise: goal pull x{cfg.follow_goal_scale:g}, circulation "
                     f"x{cfg.follow_circulation:g}")
        elif (stage in (ESCAPING, FOLLOWING)
              and _passed(x[S["escaped"]], cfg.give_up_after)):
            x[S["stage"]] = FAILED
            self.log(t, "gave up", f"escapes on for {x[S['escaped']]:.1f} s in all, the "
                     f"last {t - x[S['escape_start']]:.1f} s without "
                     f"{self._resume_by(x):.2f} m of progress; {best:.2f} m from the goal")
        if x[S["stage"]] in (ESCAPING, FOLLOWING):
            x[S["escaped"]] += self._check_period
        discrete_state.set_value(self._state, x)

    def _resume_by(self, x) -> float:
        """The progress that ends the escapes: `resume_progress`, or half the
        distance the escapes started from when that is less (near the goal)."""
        return min(self._resume, 0.5 * x[self._S["escape_best"]])

    def _waist_detour(self, context) -> float:
        q = self._position_port.Eval(context)
        dx, dy = self._goal[:2] - q[self._i_xy]
        return waist_detour(q[self._i_waist], math.atan2(dy, dx), self._waist_limit,
                            reach=arm_reach(*q[self._i_bend]))

    def _escape(self, x, t, reason: str):
        S = self._S
        x[S["stage"]], x[S["escape_best"]], x[S["escape_start"]] = ESCAPING, x[S["best"]], t
        self.log(t, "escapes on", reason)

    def _start_route(self, context, x, t) -> bool:
        """Switches to following a planned route, if routes are left and one exists."""
        S = self._S
        if x[S["routes"]] >= self._config.max_routes:
            return False
        if t == 0.0 and self._config.first_route == "timed":
            motion = self.timed_motion()
            if motion is not None and self._arc[-1] >= max(self._config.route_min, 1e-9):
                x[S["stage"]], x[S["routes"]], x[S["timed"]] = ROUTE, x[S["routes"]] + 1, 1
                x[S["route_best"]], x[S["route_time"]], x[S["ti"]] = self._arc[-1], t, 0
                self.log(t, "route", f"planned before the start: a timed motion of the "
                         f"base, {motion.duration:.2f} s and {self._arc[-1]:.2f} m to the "
                         "goal's reach, driven along while the schemas move the arm")
                return True
        nav = self.navigator()
        if nav is None:
            return False
        bx, by = self._position_port.Eval(context)[self._i_xy]
        cost = nav.cost_at(bx, by)
        waypoint = nav.waypoint(bx, by, self._config.route_lookahead)
        if (not np.isfinite(cost) or cost <= 0.0 or cost < self._config.route_min
                or waypoint is None):
            return False
        x[S["stage"]], x[S["routes"]] = ROUTE, x[S["routes"]] + 1
        x[S["route_best"]], x[S["route_time"]] = cost, t
        x[S["wx"]], x[S["wy"]] = waypoint
        x[S["px"]], x[S["py"]], x[S["wt"]] = waypoint[0], waypoint[1], t
        why = ("planned before the start" if t == 0.0 else
               f"no progress for {self._config.patience:.1f} s at "
               f"{x[S['best']]:.2f} m from the goal")
        self.log(t, "route", f"{why}: following a planned route, {cost:.1f} m "
                 "(penalised) to the goal's reach")
        return True

    def _follow_route(self, context, x, t):
        """Moves the waypoint along; ends the route at the goal's reach, or escapes
        when the route itself makes no progress."""
        S, cfg = self._S, self._config
        bx, by = self._position_port.Eval(context)[self._i_xy]
        if x[S["timed"]]:
            self._follow_timed(x, t, bx, by)
            return
        nav = self.navigator()
        cost = nav.cost_at(bx, by)
        if cost < x[S["route_best"]] - cfg.route_progress:
            x[S["route_best"]], x[S["route_time"]] = cost, t
        waypoint = nav.waypoint(bx, by, cfg.route_lookahead)
        if cost == 0.0 or waypoint is None:
            x[S["stage"]], x[S["best"]], x[S["best_time"]] = NOMINAL, np.inf, t
            self.log(t, "route done", "the base is within the arm's reach of the goal"
                     if cost == 0.0 else "the base left the planned routes")
        elif (_passed(t - x[S["route_time"]], cfg.patience)
              and _passed(t - x[S["best_time"]], cfg.patience)):
            self._escape(x, t, f"no progress along the route, nor of the end effector"
                         f" toward the goal, for {cfg.patience:.1f} s: noise and "
                         "avoid-past on")
        else:
            x[S["px"]], x[S["py"]] = self._aim(x, t)
            x[S["wx"]], x[S["wy"]] = waypoint
            x[S["wt"]] = t

    def _nearest(self, x, bx, by, steer=None) -> int:
        """The timed motion's state nearest the base, searched over the 2 s after
        the last one found; with `steer`, wheel angles count too (0.2 m per rad),
        so the search moves on while the base turns its wheels in place."""
        states = self._motion.states
        i0 = int(x[self._S["ti"]])
        window = states[i0:i0 + 40]
        d = np.hypot(window[:, 0] - bx, window[:, 1] - by)
        if steer is not None:
            d = d + 0.2 * np.abs(fold_line_angle(window[:, 2] - steer))
        return i0 + int(np.argmin(d))

    def _follow_timed(self, x, t, bx, by):
        """Ends the timed motion once the base is within the arm's reach (less
        `timed_slack`) or at its last state, and hands the base back to the schemas
        when it makes no progress along it, nor the end effector toward the goal,
        for `patience` (an arm held against an obstacle stops the damper)."""
        S, cfg = self._S, self._config
        i = self._nearest(x, bx, by)
        x[S["ti"]] = i
        remaining = self._arc[-1] - self._arc[i]
        reach = horizontal_reach(self._goal[2]) - timed_slack(cfg, self._goal[2])
        if (math.hypot(self._goal[0] - bx, self._goal[1] - by) <= reach
                or i >= len(self._arc) - 1):
            x[S["stage"]], x[S["timed"]], x[S["best"]], x[S["best_time"]] = (
                NOMINAL, 0, np.inf, t)
            self.log(t, "route done", "the timed motion brought the base within the "
                     "arm's reach of the goal")
            return
        if remaining < x[S["route_best"]] - cfg.route_progress:
            x[S["route_best"]], x[S["route_time"]] = remaining, t
        if (_passed(t - x[S["route_time"]], cfg.patience)
                and _passed(t - x[S["best_time"]], cfg.patience)):
            x[S["stage"]], x[S["timed"]], x[S["best"]], x[S["best_time"]] = (
                NOMINAL, 0, np.inf, t)
            self.log(t, "route stalled", f"no progress along the timed motion, nor of "
                     f"the end effector toward the goal, for {cfg.patience:.1f} s: the "
                     f"schemas take the base back, {remaining:.2f} m short of its end")

    def _calc_base_command(self, context, output):
        """(steering rate, drive speed, 1) while the timed motion is driven, else
        zeros: the motion's commands at its state nearest the base, with feedback
        that turns the wheels onto the motion's wheel angle one state on (5 /s)
        and, through it, the base back onto the motion's line (atan of 2 /m times
        the offset); the drive slows by the cosine of the wheels' error."""
        x = context.get_discrete_state(self._state).get_value()
        S = self._S
        if not (x[S["stage"]] == ROUTE and x[S["timed"]]):
            output.SetFromVector([0.0, 0.0, 0.0])
            return
        q = self._position_port.Eval(context)
        bx, by = q[self._i_xy]
        steer = q[self._i_steer]
        states, commands = self._motion.states, self._motion.commands
        i = self._nearest(x, bx, by, steer)
        j = min(i + 1, len(states) - 1)
        u, r = commands[i]
        heading = states[j, 2] if u >= 0 else states[j, 2] + math.pi
        ex, ey = bx - states[i, 0], by - states[i, 1]
        left = -math.sin(heading) * ex + math.cos(heading) * ey
        error = fold_line_angle(states[j, 2] - math.atan(_TRACK_OFFSET_GAIN * left) - steer)
        output.SetFromVector([r + _TRACK_STEER_GAIN * error,
                              u * max(math.cos(error), 0.0), 1.0])

    def _stage(self, context) -> float:
        return context.get_discrete_state(self._state).get_value()[0]

    def _calc_escape(self, context, output):
        stage = self._stage(context)
        cfg = self._config
        escaping, following = stage == ESCAPING, stage == FOLLOWING
        timed = context.get_discrete_state(self._state).get_value()[self._S["timed"]]
        output.SetFromVector([
            cfg.escape_noise if escaping else 0.0,
            cfg.escape_avoid_past if escaping or following else 0.0,
            cfg.follow_goal_scale if following else
            cfg.route_goal_scale if stage == ROUTE and not timed else 1.0,
            cfg.follow_circulation if following else 1.0,
            cfg.final_repulsion if stage == FINAL else 1.0,
            1.0 if stage == UNWIND else 0.0])

    def _calc_waypoint(self, context, output):
        x = context.get_discrete_state(self._state).get_value()
        S = self._S
        gain = (self._config.route_gain if x[S["stage"]] == ROUTE and not x[S["timed"]]
                else 0.0)
        output.SetFromVector([*self._aim(x, context.get_time()), gain])

    def _aim(self, x, t: float) -> tuple[float, float]:
        """Where the waypoint output is at time t: from where it was when the
        waypoint last moved, gliding after it with the check period's time constant."""
        S = self._S
        k = math.exp(-(t - x[S["wt"]]) / self._check_period)
        return (x[S["wx"]] + k * (x[S["px"]] - x[S["wx"]]),
                x[S["wy"]] + k * (x[S["py"]] - x[S["wy"]]))

    def _calc_route_heading(self, context, output):
        nav = self.navigator()
        bx, by = self._position_port.Eval(context)[self._i_xy]
        waypoint = None if nav is None else nav.waypoint(bx, by,
                                                         self._config.route_lookahead)
        output.SetFromVector([0.0, 0.0, 0.0] if waypoint is None
                             else [waypoint[0], waypoint[1], 1.0])

    def _calc_failed(self, context, output):
        output.SetAtIndex(0, 1.0 if self._stage(context) == FAILED else 0.0)
