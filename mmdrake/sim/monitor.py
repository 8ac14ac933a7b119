"""The run monitor: logs every control step and decides when a run ends.

Status (paper 4, step 1, plus the failure modes a reactive controller has):
`reached` when the end effector is within the goal tolerance; `stuck` when the
end effector's best distance to the goal has not improved by `stuck_progress` in
the last `stuck_time` seconds; otherwise the run goes on until its duration
(`timeout`, decided by the runner).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import EventStatus, LeafSystem

from mmdrake.core.avoid_static_obstacle import Proximity
from mmdrake.core.robot import DRIVE_SPEED_LIMIT, RATES, RobotModel

REPORT_RADIUS = 2.0  # m: clearances beyond this are logged as this bound
COARSE_PERIOD = 0.1  # s: how often clearance beyond the influence threshold is sampled
STILL_SPEED = 0.01  # m/s: a drive slower than this, and
STILL_RATE = 0.01  # rad/s: arm joints slower than this: the robot stands still


class RunMonitor(LeafSystem):
    """Logs time, positions, commanded rates, tip, distance to goal and clearance.

    .. pydrake_system::

        name: RunMonitor
        input_ports:
        - position
        - rates
        - requested_rates
        - limited_rates
        - base_pseudo_forces
        - damping
        - base_command (optional)
        - tip_position
        - goal_distance
        - proximity
        - query
        - pilot_failed (optional)

    Inputs: `position` (nq), `rates` (7, the commanded rates), `requested_rates`
    and `limited_rates` (7, before and after the speed limits),
    `base_pseudo_forces` (3) and `damping` (7) (for the drive's speed stages),
    `tip_position` (3), `goal_distance` (1),
    `proximity` (the avoid schema's in-range pairs) and `query` (QueryObject). It
    publishes every control period, at the same instants as the integrator's update,
    so row k holds q_k and the rates commanded from it. The step that decides the
    run's status ends the simulation (its event returns ReachedTermination).

    Clearance is the smallest signed distance between any robot geometry and any
    obstacle. Below the influence threshold it is exact at every step (the avoid
    schema's own query, reused); above it, nothing acts on the robot and a query up
    to REPORT_RADIUS samples it every COARSE_PERIOD, so the control step does not
    pay for a long-range query.

    Status `stuck` is decided here from the progress window, or, when a pilot runs,
    by the pilot (its `failed` input): the pilot escapes before it gives up.
    Contacts with moving obstacles (`moving`, their names): each time one comes
    into contact (signed distance <= 0) with the robot, counted, and apart those
    where the robot stood still (its commanded drive below STILL_SPEED and its
    arm's rates below STILL_RATE): `moving_contacts`, a list of (time, part,
    obstacle, still).

    Self-clearance is the smallest distance between the robot's own non-adjacent
    shapes (robot.SELF_PAIRS): exact at every step below
    avoid_static_obstacle.SELF_RANGE, sampled every COARSE_PERIOD above it (the
    logged row is inf there).
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict,
                 obstacle_names: dict, period: float, stop, influence: float,
                 pilot: bool = False, moving: frozenset = frozenset()):
        super().__init__()
        self._pilot = pilot
        self._moving = frozenset(moving)
        self._influence = influence
        self._coarse_every = max(1, round(COARSE_PERIOD / period))
        self._robot_ids = set(robot_geometries)
        self._geometry_names = {g: i.name for g, i in robot_geometries.items()}
        self._obstacles = dict(obstacle_names)
        self._tolerance = stop.goal_tolerance
        self._stuck_time = stop.stuck_time
        self._stuck_progress = stop.stuck_progress
        self._ports = {
            "position": self.DeclareVectorInputPort("position", robot.nq),
            "rates": self.DeclareVectorInputPort("rates", len(RATES)),
            "requested_rates": self.DeclareVectorInputPort("requested_rates", len(RATES)),
            "limited_rates": self.DeclareVectorInputPort("limited_rates", len(RATES)),
            "base_pseudo_forces": self.DeclareVectorInputPort("base_pseudo_forces", 3),
            "damping": self.DeclareVectorInputPort("damping", len(RATES)),
            "base_command": self.DeclareVectorInputPort("base_command", 3),
            "tip_position": self.DeclareVectorInputPort("tip_position", 3),
            "goal_distance": self.DeclareVectorInputPort("goal_distance", 1),
            "proximity": self.DeclareAbstractInputPort("proximity",
                                                       AbstractValue.Make(Proximity())),
            "query": self.DeclareAbstractInputPort("query",
                                                   AbstractValue.Make(QueryObject())),
        }
        self._ports["pilot_failed"] = self.DeclareVectorInputPort("pilot_failed", 1)
        self._has_command: bool | None = None
        self.DeclarePeriodicPublishEvent(period, 0.0, self._log)
        self.reset()

    def reset(self):
        """Forgets the log (call before simulating the diagram again)."""
        self.rows: dict[str, list] = {k: [] for k in (
            "t", "q", "rates", "drive_speeds", "tip", "goal_distance", "clearance",
            "self_clearance")}
        self.closest: tuple[float, str, str] = (np.inf, "", "")
        self.part_clearance: dict[str, float] = {}
        self.self_closest: tuple[float, str, str] = (np.inf, "", "")
        self.failure: str | None = None
        self.status: str | None = None
        self.status_time: float | None = None
        self._best = np.inf
        self._best_time = 0.0
        self._step = 0
        self._coarse = np.inf
        self.moving_contacts: list[tuple[float, str, str, bool]] = []
        self._touching: set[str] = set()

    def _moving_contacts(self, context, rates):
        """Notes each moving obstacle that comes into contact at this step."""
        prox = self._ports["proximity"].Eval(context)
        touching = {}
        for d, part, obstacle in zip(prox.distance, prox.part, prox.obstacle,
                                     strict=True):
            if d <= 0.0 and obstacle in self._moving:
                touching.setdefault(obstacle, part)
        still = (abs(rates[1]) < STILL_SPEED
                 and float(np.max(np.abs(rates[2:]))) < STILL_RATE)
        for obstacle, part in touching.items():
            if obstacle not in self._touching:
                self.moving_contacts.append((context.get_time(), part, obstacle, still))
        self._touching = set(touching)

    def _self_clearance(self, prox) -> float:
        distances = prox.self_distance
        if not len(distances):
            return np.inf
        best = min(distances)
        if best < self.self_closest[0]:
            i = list(distances).index(best)
            self.self_closest = (best, *prox.self_parts[i])
        return best

    def _clearance(self, context) -> float:
        prox = self._ports["proximity"].Eval(context)
        self.rows["self_clearance"].append(self._self_clearance(prox))
        if not self._obstacles:
            if self._step % self._coarse_every == 0:
                self._coarse_clearance(context)
            return np.inf
        for d, part, obstacle in zip(prox.distance, prox.part, prox.obstacle,
                                     strict=True):
            if d < self.part_clearance.get(part, np.inf):
                self.part_clearance[part] = d
            if d < self.closest[0]:
                self.closest = (d, part, obstacle)
        if len(prox):
            return min(prox.distance)
        if self._step % self._coarse_every == 0:
            self._coarse = self._coarse_clearance(context)
        return max(self._coarse, self._influence)

    def _coarse_clearance(self, context) -> float:
        """The robot-obstacle clearance up to REPORT_RADIUS, for out-of-range steps."""
        query = self._ports["query"].Eval(context)
        best = REPORT_RADIUS
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(REPORT_RADIUS):
            a, b = pair.id_A, pair.id_B
            if a in self._robot_ids and b in self._robot_ids:
                if pair.distance < self.self_closest[0]:
                    self.self_closest = (pair.distance, self._geometry_names[a],
                                         self._geometry_names[b])
                continue
            if ((a in self._obstacles and b in self._robot_ids)
                    or (b in self._obstacles and a in self._robot_ids)):
                best = min(best, pair.distance)
                part = self._geometry_names[b if a in self._obstacles else a]
                if pair.distance < self.part_clearance.get(part, np.inf):
                    self.part_clearance[part] = pair.distance
                if pair.distance < self.closest[0]:
                    self.closest = (pair.distance, part,
                                    self._obstacles[a if a in self._obstacles else b])
        return best

    def _drive_speeds(self, context, commanded: float) -> list[float]:
        """Where the drive's speed goes, stage by stage, each capped at its limit:
        the speed the base's pseudo-force would give with the wheels on its line
        (|f| / c, or the pilot's commanded speed), with the wheels where they are
        (the requested drive), after the speed limits, and after the velocity
        damper (the commanded speed). The drops between them are the speed lost to
        a weak or cancelled force, to wheels off its line, to the speed limits and
        to the damper (the run report's `drive_time_split_s`)."""
        p = self._ports
        requested = p["requested_rates"].Eval(context)[1]
        c = p["damping"].Eval(context)[1]
        command = p["base_command"]
        if self._has_command is None:  # connected or not: fixed once the diagram is
            self._has_command = command.HasValue(context)
        if self._has_command and command.Eval(context)[2]:
            force = abs(requested) * c
        else:
            fx, fy, _ = p["base_pseudo_forces"].Eval(context)
            force = math.hypot(fx, fy)
        top = DRIVE_SPEED_LIMIT
        return [min(force / c, top), min(abs(requested), top),
                abs(p["limited_rates"].Eval(context)[1]), abs(commanded)]

    def _log(self, context):
        t = context.get_time()
        p = self._ports
        distance = float(p["goal_distance"].Eval(context)[0])
        self.rows["t"].append(t)
        self.rows["q"].append(p["position"].Eval(context))  # Eval returns a copy
        rates = p["rates"].Eval(context)
        self.rows["rates"].append(rates)
        self.rows["drive_speeds"].append(self._drive_speeds(context, rates[1]))
        self.rows["tip"].append(p["tip_position"].Eval(context))
        self.rows["goal_distance"].append(distance)
        self.rows["clearance"].append(self._clearance(context))
        if self._moving:
            self._moving_contacts(context, rates)
        self._step += 1
        if self.status is None:
            self._decide(context, t, distance)
        if self.status is not None:
            return EventStatus.ReachedTermination(self, self.status)
        return EventStatus.Succeeded()

    def _decide(self, context, t: float, distance: float):
        """Sets the run's status once the goal is reached or progress stops (the
        simulator then stops at this step)."""
        p = self._ports
        if distance <= self._tolerance:
            self.status, self.status_time = "reached", t
        elif self._pilot:
            if p["pilot_failed"].Eval(context)[0]:
                self.status, self.status_time = "stuck", t
                self.failure = "the pilot gave up: no progress with the escapes on"
        elif distance < self._best - self._stuck_progress:
            self._best, self._best_time = distance, t
        elif t - self._best_time >= self._stuck_time:
            self.status, self.status_time = "stuck", t
            self.failure = (f"no progress of {self._stuck_progress} m in "
                            f"{self._stuck_time} s")

    def trajectory(self) -> dict[str, np.ndarray]:
        """The log as arrays: t (n), q (n x nq), rates (n x 7), tip (n x 3), ..."""
        return {k: np.array(v) for k, v in self.rows.items()}
