"""The pilot (paper section 6, future work): a supervisor over the reactive layer.

"Given a task to be achieved, the planner will select the type of damping
functions to be used as well as their parameterization ... monitor the progress
of the vehicle, reconfigure parameters or schemas as necessary, and terminate
execution in case of failure." The damping is chosen before the run
(`damping_choice`); `Pilot`, a LeafSystem in the diagram, runs the state machine of
`stages` at every check and sets the schemas from its stage. Before the start
(`plan_first`) it plans a timed motion of the base to within the arm's reach of the
goal (`motion_plan`; a search left unfinished by its budget before the start goes
on at the checks, a budget each, the base held: stage PLANNING) and drives the base
along it (output `base_command`, which
CommandedBase puts in place of the base's rates from the pseudo-forces) while the
schemas move the arm; after a stall it may ask the navigator for a route on the
obstacle map (`navigator`), whose waypoints go to the move-to-waypoint schema.
Every decision is an event with its time, for the run report and the recording.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.robot import DRIVE_SPEED_LIMIT, RobotModel, arm_reach
from mmdrake.extensions.unwind import waist_detour
from mmdrake.pilot.commanded_base import hold_command
from mmdrake.pilot.config import PilotConfig
from mmdrake.pilot.final_pose import INSERT_SPEED, UNFOLD_NEAR, place
from mmdrake.pilot.motion_plan import TimedMotion
from mmdrake.pilot.navigator import Navigator
from mmdrake.pilot.retuck import tucked
from mmdrake.pilot.stages import ROUTE_LOOKAHEAD, aim, schema_settings, step
from mmdrake.pilot.state import (
    INDEX_ENTRY,
    VIA_ENTRY,
    FinalPose,
    PilotEvent,
    PilotState,
    Plans,
    Reading,
    Rules,
    Stage,
)
from mmdrake.pilot.tracking import nearest_state, track_command
from mmdrake.pilot.tuck import span_at

_SETTINGS = ("noise_gain", "avoid_past_gain", "goal_scale", "circulation_scale",
             "repulsion_scale", "unwind")
_STAGES = tuple(Stage)  # by value: the stages are numbered 0, 1, ...
assert all(stage == i for i, stage in enumerate(_STAGES))


class Pilot(LeafSystem):
    """Watches progress and reconfigures the schemas (see the module docstring).

    .. pydrake_system::

        name: Pilot
        input_ports:
        - goal_distance
        - position
        - threat (optional)
        output_ports:
        - noise_gain
        - avoid_past_gain
        - goal_scale
        - circulation_scale
        - repulsion_scale
        - unwind
        - waypoint
        - route_heading
        - base_command
        - failed
        - configuration
        - configuration_gain
        - events

    Inputs: `goal_distance` (1), the end effector's distance to the goal,
    `position` (nq), and `threat` (1), the avoid-moving-obstacle schema's (0 when
    unconnected): above 0, the timed motion yields the base (stage YIELD).
    Outputs of size 1, set by the stage (`stages.schema_settings`):
    `noise_gain` and `avoid_past_gain`, the escapes' extra gains; `goal_scale`,
    `circulation_scale` and `repulsion_scale`, the scales of the goal's pull, of
    the circulation and of the repulsive fields; `unwind`, the waist's unwinding
    switch. `waypoint` (3): x, y and gain for the move-to-waypoint schema (gain 0
    off a route, and then zeros), gliding after the navigator's waypoint
    (`stages.aim`).
    `route_heading` (3): x, y of the navigator's waypoint from the base's position
    and 1, or zeros without one (nor before its cost-to-go is done; the avoid schema
    asks for it only when it chooses its circulation's sense).
    `base_command` (3): steering rate, drive speed and 1 while the timed motion is
    driven, (0, 0, 1) while it is planned, else zeros. `failed` (1): 1 once the
    pilot has given up. `events` (abstract): the tuple of PilotEvents so far.
    `configuration` (5): the final pose's arm joints (`final`, a state.FinalPose,
    its carry pose in stage TIMED, the arm upright in stage TUCKED (`tuck`), or
    zeros) for the
    move-to-configuration schema's `target`;
    `configuration_gain` (1): its gain scale, set by the stage. In stages CONFIGURE
    to REACH `base_command` holds the base at its place (`final_pose.place`,
    `commanded_base.hold_command`).

    State: the PilotState as a discrete vector, updated at every check; the events
    as abstract state, starting from `initial_events` (decided before the run),
    appended by an unrestricted update at the same checks: Drake performs it
    before the discrete update, on the same state and inputs, so both make the
    same transition.
    """

    def __init__(self, config: PilotConfig, robot: RobotModel, goal, *,
                 navigator: Callable[[], Navigator | None] | None = None,
                 motion_plan: Callable[[], TimedMotion | None] | None = None,
                 initial_events: Sequence[PilotEvent] = (),
                 final: FinalPose | None = None, gaps=None, fallback=None,
                 waist_margin: float = 0.35, progress: float = 0.01,
                 check_period: float = 0.1, resume_progress: float = 0.25):
        """`config` has the four user fields (a PilotConfig, or any object with
        them); `motion_plan` (a TimedMotion, None, or a search with `advance`,
        as `motion_plan.ReachPlan`) is called here when `config.plan_first`, and
        `navigator` too (finished by its `advance` budgets, `state.Plans`);
        `fallback`, a function of the motion planned before the start giving a pose
        in reserve or None (`final_pose.fallback_start`), is called after it;
        `progress` (m) is the least gain in goal distance that counts,
        `waist_margin` (rad) how near its limit the waist counts as held there,
        `resume_progress` (m) the progress that ends the escapes far from the
        goal."""
        super().__init__()
        self._i_waist = robot.q_index["waist"]
        self._i_bend = [robot.q_index[n] for n in ("shoulder", "elbow", "wrist_tilt")]
        self._i_xy = [robot.q_index["base_x"], robot.q_index["base_y"]]
        self._i_steer = robot.q_index["steer"]
        self._waist_limit = float(robot.q_upper[self._i_waist])
        self._rules = Rules(
            patience=float(config.patience), give_up_after=float(config.give_up_after),
            plan_first=bool(config.plan_first), progress=float(progress),
            resume=float(resume_progress),
            waist_pinned=self._waist_limit - float(waist_margin),
            check_period=float(check_period))
        plan = motion_plan() if config.plan_first and motion_plan is not None else None
        search = plan if hasattr(plan, "advance") else None
        self._plans = Plans(goal, None if search else plan, navigator, search=search,
                            final=final, gaps=gaps)
        self._final = final
        self._last_transition = None
        # Each stage's settings, fixed at construction (read at every step).
        self._settings = tuple(schema_settings(stage, final is not None)
                               for stage in _STAGES)
        self._i_arm = robot.arm_q
        self._plans.prepare()
        if fallback is not None and final is None:
            self._plans.fallback = fallback(self._plans.motion)
        self._pose = final or self._plans.fallback  # the final pose's stages' pose
        self._state = self.DeclareDiscreteState(PilotState().to_vector())
        self._events = self.DeclareAbstractState(AbstractValue.Make(tuple(initial_events)))
        self._distance_port = self.DeclareVectorInputPort("goal_distance", 1)
        self._position_port = self.DeclareVectorInputPort("position", robot.nq)
        self._threat = OptionalInput(self.DeclareVectorInputPort("threat", 1), 0.0)
        self.DeclarePeriodicUnrestrictedUpdateEvent(check_period, 0.0, self._log_events)
        self.DeclarePeriodicDiscreteUpdateEvent(check_period, 0.0, self._update)
        for name in _SETTINGS:
            self.DeclareVectorOutputPort(name, BasicVector(1), self._setting(name),
                                         {self.xd_ticket()})
        self.DeclareVectorOutputPort("waypoint", BasicVector(3), self._calc_waypoint,
                                     {self.xd_ticket(), self.time_ticket()})
        self.DeclareVectorOutputPort("route_heading", BasicVector(3),
                                     self._calc_route_heading,
                                     {self._position_port.ticket()})
        self.DeclareVectorOutputPort("base_command", BasicVector(3),
                                     self._calc_base_command,
                                     {self.xd_ticket(), self._position_port.ticket()})
        self.DeclareVectorOutputPort("failed", BasicVector(1), self._calc_failed,
                                     {self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "configuration", BasicVector(len(robot.arm_q)), self._calc_configuration,
            {self.xd_ticket(), self._position_port.ticket()})
        self.DeclareVectorOutputPort("configuration_gain", BasicVector(1),
                                     self._setting("configuration_gain"),
                                     {self.xd_ticket()})
        self.DeclareAbstractOutputPort(
            "events", lambda: AbstractValue.Make(()),
            lambda context, output: output.set_value(self._events_of(context)),
            {self.abstract_state_ticket(self._events)})

    @property
    def fallback(self) -> FinalPose | None:
        """The pose in reserve (`final_pose.fallback_start`), or None."""
        return self._plans.fallback

    @property
    def planned_motion(self) -> TimedMotion | None:
        """The timed motion planned before the start (for the recording), or None."""
        return self._plans.motion

    def state(self, context) -> PilotState:
        """The pilot's state in its context."""
        return PilotState.from_vector(context.get_discrete_state(self._state).get_value())

    def events(self, context) -> list[PilotEvent]:
        """The pilot's events so far in its context, oldest first."""
        return list(self._events_of(context))

    def _events_of(self, context) -> tuple[PilotEvent, ...]:
        return context.get_abstract_state(int(self._events)).get_value()

    def _stage(self, context) -> Stage:
        return _STAGES[int(context.get_discrete_state(self._state).GetAtIndex(0))]

    def _index(self, context) -> int:
        """The state's `index` (the timed motion's state last found nearest)."""
        return int(context.get_discrete_state(self._state).GetAtIndex(INDEX_ENTRY))

    def _via(self, context) -> int:
        """The state's `via` (the planned path's waypoint pulled to)."""
        return int(context.get_discrete_state(self._state).GetAtIndex(VIA_ENTRY))

    def _reading(self, context) -> Reading:
        q = self._position_port.Eval(context)
        bx, by = q[self._i_xy]
        dx, dy = self._plans.goal[:2] - q[self._i_xy]
        detour = waist_detour(q[self._i_waist], math.atan2(dy, dx), self._waist_limit,
                              reach=arm_reach(*q[self._i_bend]))
        error = offset = approach = via = 0.0
        if (pose := self._pose) is not None:
            error = float(np.linalg.norm(np.asarray(pose.arm) - q[self._i_arm]))
            offset = math.hypot(pose.base[0] - bx, pose.base[1] - by)
            approach = math.hypot(pose.approach[0] - bx, pose.approach[1] - by)
            if pose.path:
                place, arm = pose.waypoint(self._via(context))
                via = math.hypot(place[0] - bx, place[1] - by) + float(
                    np.linalg.norm(np.asarray(arm) - q[self._i_arm]))
        return Reading(time=context.get_time(),
                       goal_distance=float(self._distance_port.Eval(context)[0]),
                       base=(float(bx), float(by)), waist=float(q[self._i_waist]),
                       detour=detour, configuration_error=error, final_offset=offset,
                       approach_offset=approach, via_offset=via,
                       threat=float(self._threat.value(context)))

    def _transition(self, context):
        # Drake asks for a check's transition twice (the events' update, then the
        # state's) from the same state and reading: the second is the first's.
        state, reading = self.state(context), self._reading(context)
        last = self._last_transition
        if last is not None and last[0] == state and last[1] == reading:
            return last[2]
        new = step(state, reading, self._rules, self._plans)
        self._last_transition = (state, reading, new)
        return new

    def _update(self, context, discrete_state):
        new, _ = self._transition(context)
        discrete_state.set_value(self._state, new.to_vector())

    def _log_events(self, context, state):
        # A check without events changes nothing: saying so keeps the simulator from
        # writing the pilot's state back, which would invalidate every output
        # downstream and recompute the whole control step for the update.
        _, events = self._transition(context)
        if not events:
            return EventStatus.DidNothing()
        state.get_mutable_abstract_state(int(self._events)).set_value(
            self._events_of(context) + events)
        return EventStatus.Succeeded()

    def _setting(self, name: str):
        """The calc of the output `name`, one of the stage's SchemaSettings."""
        def calc(context, output):
            output.SetAtIndex(0, getattr(self._settings[self._stage(context)], name))
        return calc

    def _calc_waypoint(self, context, output):
        # Off a route (gain 0) the schema reads nothing else: no state to build.
        gain = self._settings[self._stage(context)].waypoint_gain
        if gain == 0.0:
            output.SetFromVector([0.0, 0.0, 0.0])
            return
        s = self.state(context)
        output.SetFromVector([*aim(s, context.get_time(), self._rules.check_period),
                              gain])

    def _calc_route_heading(self, context, output):
        # The navigator as the last check saw it (none at a check's own time), its
        # plan on the latest map: the circulation reads this once, for its sense.
        nav = self._plans.navigator(context.get_time() / self._rules.check_period - 1e-6,
                                    latest=True)
        bx, by = self._position_port.Eval(context)[self._i_xy]
        waypoint = None if nav is None else nav.waypoint(bx, by, ROUTE_LOOKAHEAD)
        output.SetFromVector([0.0, 0.0, 0.0] if waypoint is None
                             else [waypoint[0], waypoint[1], 1.0])

    def _calc_base_command(self, context, output):
        """`tracking.track_command` at the timed motion's state nearest the base
        while it is driven, zero rates while it is planned, else zeros."""
        stage = self._stage(context)
        held = (place(stage, self._plans, self._via(context)) if self._pose is not None
                else None)
        if held is not None:
            q = self._position_port.Eval(context)
            bx, by = q[self._i_xy]
            top = INSERT_SPEED if stage == Stage.INSERT else DRIVE_SPEED_LIMIT
            output.SetFromVector([*hold_command(held, bx, by, q[self._i_steer], top),
                                  1.0])
            return
        if stage == Stage.PLANNING:  # the base held
            output.SetFromVector([0.0, 0.0, 1.0])
            return
        if stage != Stage.TIMED and stage != Stage.TUCKED:
            output.SetFromVector([0.0, 0.0, 0.0])
            return
        q = self._position_port.Eval(context)
        if stage == Stage.TUCKED and self.state(context).retucked and not tucked(
                q[self._i_arm]):  # the base held while the arm tucks
            output.SetFromVector([0.0, 0.0, 1.0])
            return
        bx, by = q[self._i_xy]
        steer = q[self._i_steer]
        motion = self._plans.motion
        i = nearest_state(motion, self._index(context), bx, by, steer)
        rate, speed = track_command(motion, i, bx, by, steer)
        output.SetFromVector([rate, speed, 1.0])

    def _calc_configuration(self, context, output):
        """The final pose's arm joints, its carry pose in stage TIMED and in CONFIGURE
        until the base is at the approach (with a planned path, in CONFIGURE its
        waypoint's); zeros without;
        in stage TUCKED the arm upright, the waist at the gap's span's angle (held
        where it is when tucked after a stall, `retuck`)."""
        final, stage = self._pose, self._stage(context)
        if stage == Stage.TUCKED:
            span = span_at(self._plans.tuck_spans,
                           float(self._plans.arc[self._index(context)]))
            waist = 0.0 if span is None else span[2]
            if span is None and self.state(context).retucked:  # the waist held
                waist = float(self._position_port.Eval(context)[self._i_waist])
            output.SetFromVector([waist, 0.0, 0.0, 0.0, 0.0])
            return
        if final is None:
            output.SetFromVector(np.zeros(len(self._i_arm)))
            return
        if stage == Stage.CONFIGURE and final.path:
            output.SetFromVector(final.waypoint(self._via(context))[1])
            return
        carried = stage in (Stage.TIMED, Stage.YIELD) or (
            stage == Stage.CONFIGURE and self._away(context))
        output.SetFromVector(final.carry if carried and final.carry else final.arm)

    def _away(self, context) -> bool:
        """Whether the base is farther than UNFOLD_NEAR from the final pose's approach."""
        bx, by = self._position_port.Eval(context)[self._i_xy]
        return math.hypot(self._pose.approach[0] - bx,
                          self._pose.approach[1] - by) > UNFOLD_NEAR

    def _calc_failed(self, context, output):
        output.SetAtIndex(0, 1.0 if self._stage(context) == Stage.FAILED else 0.0)
