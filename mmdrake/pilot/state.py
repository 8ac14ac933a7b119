"""The pilot's data (paper section 6): its stages, its state between checks, what it
reads at a check, its rules and its plans. All of it is plain and immutable but
`Plans`, whose searches go on a budget at a time (`Plans.work`)."""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable

import numpy as np

from mmdrake.core.robot import horizontal_reach
from mmdrake.pilot.motion_plan import TimedMotion, timed_slack
from mmdrake.pilot.navigator import Navigator


class Stage(enum.IntEnum):
    """What the pilot is doing; each stage sets the schemas its own way
    (`stages.schema_settings`)."""

    NOMINAL = 0  # the reactive layer alone
    ESCAPING = 1  # noise and avoid-past on (paper 2.3)
    FOLLOWING = 2  # following the obstacles' boundary, the goal's pull cut
    FAILED = 3  # given up: the run ends
    FINAL = 4  # the final approach: the repulsive fields scaled down near the goal
    ROUTE = 5  # the navigator's waypoints for the move-to-waypoint schema
    UNWIND = 6  # the waist turning the long way round
    TIMED = 7  # the base driven along the timed motion planned before the start
    PLANNING = 8  # the base held while the timed motion's search goes on, a budget a check
    CONFIGURE = 9  # the arm pulled to the final pose's joints, the base at the approach
    INSERT = 10  # the base driven straight from the approach to the final pose's place
    REACH = 11  # the goal's pull back on from the final pose, the base held
    TUCKED = 12  # the timed motion through a gap, the arm tucked (`tuck`)
    YIELD = 13  # the timed motion paused, the base the schemas': a moving obstacle near


@dataclasses.dataclass(frozen=True)
class PilotEvent:
    """One decision of the pilot: when (s), what, and why."""

    time: float
    action: str
    reason: str


@dataclasses.dataclass(frozen=True)
class PilotState:
    """The pilot's state between checks; in the Context as a vector (`to_vector`)."""

    stage: Stage = Stage.NOMINAL
    best: float = math.inf  # m: the least goal distance, by steps of Rules.progress
    best_time: float = 0.0  # s: when it was reached
    escape_best: float = math.inf  # m: `best` when the escapes went on
    escape_start: float = 0.0  # s: when the escapes went on
    escaped: float = 0.0  # s: the time with the escapes on, in all
    route_best: float = math.inf  # m: the least cost-to-go (or arc left) of the route
    route_time: float = 0.0  # s: when it was reached, or when the unwinding started
    routes: int = 0  # routes started
    unwinds: int = 0  # unwindings started
    waypoint_x: float = 0.0  # m: the navigator's waypoint
    waypoint_y: float = 0.0
    glide_x: float = 0.0  # m: where the waypoint output was when the waypoint moved
    glide_y: float = 0.0
    glide_time: float = 0.0  # s: when the waypoint moved
    index: int = 0  # the timed motion's state last found nearest the base
    fallbacks: int = 0  # the pose in reserve handed to the arm (0 or 1)
    via: int = 0  # the final pose's planned path: the waypoint the robot is pulled to
    retucked: int = 0  # the arm tucked for the rest of the timed motion after a stall

    def to_vector(self) -> np.ndarray:
        return np.array([float(getattr(self, f.name)) for f in _FIELDS])

    @classmethod
    def from_vector(cls, x) -> PilotState:
        return cls(*(cast(v) for cast, v in zip(_FIELD_CASTS, x.tolist(), strict=True)))


_FIELDS = dataclasses.fields(PilotState)
_CASTS = {"Stage": lambda v: Stage(int(v)), "int": int, "float": float}
_FIELD_CASTS = tuple(_CASTS[f.type] for f in _FIELDS)
INDEX_ENTRY = [f.name for f in _FIELDS].index("index")  # `index`'s place in the vector
VIA_ENTRY = [f.name for f in _FIELDS].index("via")  # `via`'s place in the vector


Transition = tuple[PilotState, tuple[PilotEvent, ...]]


def transition_to(state: PilotState, t: float, action: str, reason: str,
                  **changes) -> Transition:
    """The state with `changes`, and the event of the change at time t."""
    return dataclasses.replace(state, **changes), (PilotEvent(float(t), action, reason),)


def passed(elapsed: float, span: float) -> bool:
    """elapsed >= span, for times that are sums and multiples of the check period
    in floating point (1.5 s can come out as 1.4999999999999)."""
    return elapsed >= span - 1e-9


@dataclasses.dataclass(frozen=True)
class Reading:
    """What the pilot reads at a check."""

    time: float  # s
    goal_distance: float  # m: the end effector's distance to the goal
    base: tuple[float, float]  # m: the base's position
    waist: float  # rad: the waist's angle
    detour: float  # schemas.waist_detour: +-1 when the goal's bearing is past the limit
    configuration_error: float = 0.0  # rad: the arm's distance to the final pose's joints
    approach_offset: float = 0.0  # m: the base's distance to the final pose's approach
    final_offset: float = 0.0  # m: the base's distance to the final pose's base
    via_offset: float = 0.0  # m + rad: the base's and the arm's to the path's waypoint
    threat: float = 0.0  # avoid-moving-obstacle's threat: > 0, a moving obstacle approaches


@dataclasses.dataclass(frozen=True)
class Rules:
    """The pilot's rules for one run: the user's `patience`, `give_up_after` and
    `plan_first`, and what the diagram sets (the progress that counts, the waist
    angle held at its limit, the check period)."""

    patience: float = 1.5  # s
    give_up_after: float = 15.0  # s
    plan_first: bool = True
    progress: float = 0.01  # m: a smaller gain in goal distance is no progress
    resume: float = 0.25  # m: the progress that ends the escapes, far from the goal
    waist_pinned: float = math.inf  # rad: |waist| from which it is held at its limit
    check_period: float = 0.1  # s


@dataclasses.dataclass(frozen=True)
class FinalPose:
    """A collision-free final pose for a confined goal (inverse kinematics before
    the run): where the base stands and the arm joints' angles (ARM_JOINTS order),
    and the approach: the base's place from which driving it straight to `base`,
    the arm in the pose, sweeps only clear poses (checked before the run)."""

    base: tuple[float, float]  # m
    arm: tuple[float, ...]  # rad
    approach: tuple[float, float]  # m: the base's place before the arm goes in
    carry: tuple[float, ...] = ()  # rad: the arm on the way (the pose's, folded upright)
    radius: float = 0.1  # m: the timed motion ends this near the approach (1.5x: done)
    path: tuple[tuple[float, ...], ...] = ()  # the way there (`joint_path`): (x, y, arm)s

    def waypoint(self, via: int) -> tuple[tuple[float, float], tuple[float, ...]]:
        """The base's place and the arm's joints of the path's waypoint `via`."""
        w = self.path[min(via, len(self.path) - 1)]
        return (w[0], w[1]), tuple(w[2:])


PRESTART_PLAN = 30000  # (units of work): the timed motion's search before the start
PRESTART_NAV = 100000  # (cells): the navigator's cost-to-go relaxed before the start
PLAN_BUDGET = 30  # (units of work): the timed motion's search at each check
NAV_BUDGET = 8000  # (cells): the navigator's cost-to-go relaxed at each check


class Plans:
    """The routes the pilot can hand out for a goal: the timed motion (or None),
    and the navigator (`navigator`: its factory, or None); `final`, the final pose
    of a confined goal (or None); `gaps`, a function of a timed motion giving its
    spans through gaps (`tuck.gap_spans`), or None: `tuck_spans`.

    `search` is the timed motion's search when it was not done before the start
    (an object with `advance(budget)`, `done` and `motion`, as
    `motion_plan.ReachPlan`). `prepare` makes the navigator and gives both
    searches their budget before the start; `work` then gives them their budget
    at each check, once a check (Drake evaluates a check's transition twice); a
    navigator that plans again as its map grows (`refresh(budget)`, as
    `MapNavigator`) gets the navigator's budget at every check once ready.
    What the checks see is a function of the check's number alone (`planning_at`,
    `navigator(check)`: the check each search ended at is kept), so a diagram
    simulated again makes the same run. Without `prepare` the navigator is made
    and finished the first time it is asked for."""

    def __init__(self, goal, motion: TimedMotion | None = None,
                 navigator: Callable[[], Navigator | None] | None = None,
                 search=None, final: FinalPose | None = None, gaps=None):
        self.goal = np.asarray(goal, dtype=float)
        self.search = search
        self.final = final
        self.fallback = None  # a FinalPose in reserve (`final_pose.fallback_start`)
        self._gaps = gaps
        self._set_motion(motion)
        # The timed motion ends within the arm's reach of the goal, less the slack.
        self.reach = horizontal_reach(self.goal[2]) - timed_slack(self.goal[2])
        self._make_navigator = navigator
        self._navigator = None
        self._refresh = None
        self._worked = -1  # the last check given its budget
        # The checks (-1: before the start) from which the search is done or stopped,
        # and the navigator ready.
        self._search_done = -1 if search is None else math.inf
        self._search_stopped = math.inf
        self._navigator_ready = -1

    def _set_motion(self, motion: TimedMotion | None):
        self.motion = motion
        self.arc = None if motion is None else motion.arc
        self.tuck_spans = (() if motion is None or self._gaps is None
                           else self._gaps(motion))

    def planning_at(self, check: float) -> bool:
        """Whether the timed motion's search still goes on at check `check`."""
        return check < min(self._search_done, self._search_stopped)

    def _make(self):
        if self._navigator is None and self._make_navigator is not None:
            self._navigator = self._make_navigator()
            self._make_navigator = None
            if getattr(self._navigator, "ready", True) is False:
                self._navigator_ready = math.inf
            # A navigator that plans again as its map grows (`MapNavigator`).
            self._refresh = getattr(self._navigator, "refresh", None)

    def prepare(self):
        """The navigator made; both searches their budgets before the start."""
        self._make()
        self._work(-1, PRESTART_NAV, PRESTART_PLAN)

    def _work(self, check: int, cells: int, units: int | None):
        nav = self._navigator
        if self._navigator_ready > check:
            if not nav.ready and nav.advance(cells):
                self._navigator_ready = check
        elif self._refresh is not None:
            self._refresh(cells)
        search = self.search
        if units and self._search_done > check and (search.done or
                                                     search.advance(units)):
            self._search_done = check
            self._set_motion(search.motion)

    def work(self, check: int, stage: Stage):
        """Check number `check`'s budgets (nothing the second time): the
        navigator's until it is done, the timed motion's in stage PLANNING (after
        it, a search left unfinished is stopped)."""
        if check <= self._worked:
            return
        self._worked = check
        planning = stage == Stage.PLANNING and check < self._search_stopped
        self._work(check, NAV_BUDGET, PLAN_BUDGET if planning else None)
        if not planning and check > 0 and self._search_stopped == math.inf \
                and self._search_done > check:
            self._search_stopped = check

    def navigator(self, check: float = math.inf, latest: bool = False) -> Navigator | None:
        """The navigator if its cost-to-go is done by check `check`, else None.
        `latest`: one that plans again as its map grows first makes its plan on the
        latest map at once (`refresh` without a budget), for a read that must see it."""
        if self._navigator is None and self._make_navigator is not None:
            self._make()
            if self._navigator_ready > -1:
                self._navigator.advance()
                self._navigator_ready = -1
        if self._navigator_ready > check:
            return None
        if latest and self._refresh is not None:
            self._refresh()
        return self._navigator
