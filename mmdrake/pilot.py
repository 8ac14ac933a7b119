"""The pilot (paper section 6, future work): a supervisor over the reactive layer.

"Given a task to be achieved, the planner will select the type of damping functions
to be used as well as their parameterization ... monitor the progress of the
vehicle, reconfigure parameters or schemas as necessary, and terminate execution in
case of failure." Here:

- `select_damping` picks the damping functions for a task before the run, when the
  scenario does not give them: constant damping set so that the drive runs at its
  top speed and the arm reaches out on the way (`fast_damping`), chosen on the
  success suite over the paper's equal damping and the figure-2 functions, both of
  which reach the goal later (see the README's measurements).
- `Pilot`, a LeafSystem in the diagram, watches the end effector's progress toward
  the goal. When it stalls for `patience` seconds it switches the escape schemas on
  (noise and avoid-past, paper 2.3); if that does not get it going within
  `follow_after` seconds it follows the obstacles' boundary (the goal's pull cut to
  `follow_goal_scale`, circulation raised by `follow_circulation`, its sense held:
  the reactive form of a bug algorithm, which gets out of pockets); it goes back to
  nominal once progress resumes, and once the escapes have been on for
  `give_up_after` seconds in all, ends the run as failed instead of letting it run
  to the time limit.
  Every decision is an event with its time, for the run report and the recording.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake import scenario as sc
from mmdrake.damping import PiecewiseLinear

NOMINAL, ESCAPING, FOLLOWING, FAILED = 0.0, 1.0, 2.0, 3.0


def fast_damping() -> dict[str, PiecewiseLinear]:
    """Constant damping for speed: steer 0.5, drive 0.4, arm joints 0.3.

    With the unit goal pull the drive's pseudo-force gives 2.5 m/s, so the base
    runs at its 1.22 m/s limit, and the arm joints move three times faster than
    with unit damping, finishing their reach while the base travels.
    """
    arm = PiecewiseLinear([], [0.3])
    return {"steer": PiecewiseLinear([], [0.5]), "drive": PiecewiseLinear([], [0.4]),
            "waist": arm, "shoulder": arm, "elbow": arm, "wrist_tilt": arm,
            "wrist_twist": arm}


def select_damping(s: sc.Scenario):
    """(damping functions by rate or None to keep the scenario's, reason)."""
    if s.controller.damping != sc.DampingConfig():
        return None, "scenario damping kept: given explicitly"
    return fast_damping(), ("fast constant damping: the drive at its top speed, "
                            "the arm reaching out on the way")


@dataclasses.dataclass
class PilotEvent:
    """One decision of the pilot."""

    time: float
    action: str
    reason: str


class Pilot(LeafSystem):
    """Watches progress and reconfigures the escape schemas (see module docstring).

    Input  `goal_distance` (1): the end effector's distance to the goal.
    Output `escape` (4): extra gain for noise, extra gain for avoid-past, scale of
    the goal's pull, scale of circulation.
    Output `failed` (1): 1 once the pilot has given up.
    State: stage (nominal, escaping, failed), best distance, time of the best,
    best distance and time when the escapes went on, and the time spent escaping in
    all. While escaping, only progress of `resume_progress` counts (noise alone
    makes small gains); a run that has spent `give_up_after` seconds escaping ends.
    """

    def __init__(self, config: sc.PilotConfig, *, progress: float = 0.01,
                 check_period: float = 0.1, resume_progress: float = 0.25):
        super().__init__()
        self._config = config
        self._progress = float(progress)
        self._resume = float(resume_progress)
        self._state = self.DeclareDiscreteState([NOMINAL, np.inf, 0.0, np.inf, 0.0, 0.0])
        self._check_period = float(check_period)
        self._distance_port = self.DeclareVectorInputPort("goal_distance", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(check_period, 0.0, self._update)
        self.DeclareVectorOutputPort("escape", BasicVector(4), self._calc_escape,
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort("failed", BasicVector(1), self._calc_failed,
                                     {self.xd_ticket()})
        self.initial_events: list[PilotEvent] = []
        self.reset()

    def reset(self):
        """Forgets the run's events, keeping those decided before it (damping)."""
        self.events: list[PilotEvent] = list(self.initial_events)

    def log(self, time: float, action: str, reason: str):
        self.events.append(PilotEvent(float(time), action, reason))

    def _update(self, context, discrete_state):
        (stage, best, best_time, escape_best, escape_start,
         escaped) = context.get_discrete_state(self._state).get_value()
        t = context.get_time()
        d = self._distance_port.Eval(context)[0]
        cfg = self._config
        if stage == FAILED:
            return
        if d < best - self._progress:
            best, best_time = d, t
        if stage == NOMINAL and t - best_time >= cfg.patience:
            stage, escape_best, escape_start = ESCAPING, best, t
            self.log(t, "escapes on", f"no progress for {t - best_time:.1f} s at "
                     f"{best:.2f} m from the goal: noise and avoid-past on")
        elif stage in (ESCAPING, FOLLOWING) and best < escape_best - self._resume:
            stage, best_time = NOMINAL, t
            self.log(t, "escapes off", f"progress resumed: {best:.2f} m to the goal")
        elif stage == ESCAPING and t - escape_start >= cfg.follow_after:
            stage = FOLLOWING
            self.log(t, "follow boundary", f"still no progress after {cfg.follow_after:.1f}"
                     f" s of noise: goal pull x{cfg.follow_goal_scale:g}, circulation "
                     f"x{cfg.follow_circulation:g}")
        elif stage != NOMINAL and escaped >= cfg.give_up_after:
            stage = FAILED
            self.log(t, "gave up", f"escapes on for {escaped:.1f} s in all, the last "
                     f"{t - escape_start:.1f} s without {self._resume:.2f} m of "
                     f"progress; {best:.2f} m from the goal")
        if stage in (ESCAPING, FOLLOWING):
            escaped += self._check_period
        discrete_state.set_value(
            self._state, [stage, best, best_time, escape_best, escape_start, escaped])

    def _stage(self, context) -> float:
        return context.get_discrete_state(self._state).get_value()[0]

    def _calc_escape(self, context, output):
        stage = self._stage(context)
        cfg = self._config
        escaping, following = stage == ESCAPING, stage == FOLLOWING
        output.SetFromVector([
            cfg.escape_noise if escaping else 0.0,
            cfg.escape_avoid_past if escaping or following else 0.0,
            cfg.follow_goal_scale if following else 1.0,
            cfg.follow_circulation if following else 1.0])

    def _calc_failed(self, context, output):
        output.SetAtIndex(0, 1.0 if self._stage(context) == FAILED else 0.0)
