"""The pilot's state machine (paper section 6), transition by transition, without a
diagram: given these readings in this stage, it goes to that stage; then the
LeafSystem's ports, its state and events in the Context."""

import dataclasses
import math

import numpy as np
import pytest

from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.robot import MIN_CONTACT_FREE_GOAL_HEIGHT, horizontal_reach
from mmdrake.pilot import stages
from mmdrake.pilot import state as state_module
from mmdrake.pilot.config import PilotConfig
from mmdrake.pilot.damping_choice import choose_damping, fast_damping
from mmdrake.pilot.motion_plan import (
    TIMED_LOW_SLACK,
    TIMED_RING,
    TIMED_SLACK,
    TimedMotion,
    timed_slack,
)
from mmdrake.pilot.navigator import inner_reach
from mmdrake.pilot.stages import (
    ESCAPE_AVOID_PAST,
    ESCAPE_NOISE,
    FINAL_RANGE,
    FINAL_REPULSION,
    FOLLOW_AFTER,
    FOLLOW_CIRCULATION,
    FOLLOW_GOAL_SCALE,
    MAX_ROUTES,
    MAX_UNWINDS,
    ROUTE_GAIN,
    ROUTE_GOAL_SCALE,
    ROUTE_MIN,
    aim,
    passed,
    schema_settings,
    step,
)
from mmdrake.pilot.state import PilotEvent, PilotState, Plans, Reading, Rules, Stage
from mmdrake.pilot.tracking import nearest_state

GOAL = (3.0, 0.0, 0.6)
RULES = Rules(patience=1.5, give_up_after=15.0, plan_first=True, progress=0.01,
              resume=0.25, waist_pinned=2.5, check_period=0.1)


class Route:
    """A navigator stand-in: the same cost-to-go and waypoint everywhere."""

    def __init__(self, cost=1.0, waypoint=(1.0, 0.0)):
        self.cost, self.point = cost, waypoint

    def cost_at(self, x, y):
        return self.cost

    def waypoint(self, x, y, lookahead=1.0):
        return None if self.point is None else np.array(self.point, dtype=float)


def straight_motion(length=2.0, n=41):
    """A timed motion along +x from the origin, `length` m in n states."""
    states = np.column_stack([np.linspace(0.0, length, n), np.zeros(n), np.zeros(n)])
    return TimedMotion(0.05, states, np.column_stack([np.ones(n), np.zeros(n)]))


def plans(route=None, motion=None):
    return Plans(GOAL, motion, None if route is None else (lambda: route))


def reading(t, d=1.0, base=(0.0, 0.0), waist=0.0, detour=0.0):
    return Reading(time=t, goal_distance=d, base=base, waist=waist, detour=detour)


def state(stage=Stage.NOMINAL, **fields):
    return PilotState(stage=stage, **fields)


def actions(events):
    return [e.action for e in events]


# The start and progress.

def test_at_the_start_with_plan_first_the_base_drives_the_timed_motion():
    motion = straight_motion()
    new, events = step(state(), reading(0.0), RULES, plans(Route(), motion))
    assert new.stage == Stage.TIMED and new.routes == 1 and new.index == 0
    assert new.route_best == motion.arc[-1] and new.route_time == 0.0
    assert actions(events) == ["route"] and "timed motion" in events[0].reason


def test_at_the_start_without_a_timed_motion_the_navigators_route_is_taken():
    new, events = step(state(), reading(0.0), RULES, plans(Route(2.0, (1.0, 0.5))))
    assert new.stage == Stage.ROUTE and new.routes == 1 and new.route_best == 2.0
    assert (new.waypoint_x, new.waypoint_y) == (1.0, 0.5) == (new.glide_x, new.glide_y)
    assert events[0].reason.startswith("planned before the start")


def test_at_the_start_a_route_too_short_to_matter_is_not_taken():
    short = straight_motion(length=0.5 * ROUTE_MIN)
    for p in (plans(Route(0.5 * ROUTE_MIN)), plans(None, short)):
        assert step(state(), reading(0.0), RULES, p) == (state(best=1.0), ())
    without = dataclasses.replace(RULES, plan_first=False)
    assert step(state(), reading(0.0), without, plans(Route()))[0].stage == Stage.NOMINAL


def test_progress_counts_by_steps_of_the_progress_rule():
    s = state(best=1.0, best_time=0.0)
    assert step(s, reading(0.5, d=0.995), RULES, plans())[0] == s
    new, _ = step(s, reading(0.5, d=0.98), RULES, plans())
    assert (new.best, new.best_time) == (0.98, 0.5)


def test_no_action_before_the_patience_runs_out():
    s = state(best=1.0, best_time=0.1)
    assert step(s, reading(1.5, d=1.0), RULES, plans(Route())) == (s, ())


# NOMINAL and FINAL, stalled.

def test_a_stall_near_the_goal_starts_the_final_approach():
    s = state(best=0.5 * FINAL_RANGE)
    new, events = step(s, reading(1.5, d=0.5 * FINAL_RANGE), RULES, plans(Route()))
    assert new.stage == Stage.FINAL and new.best_time == 1.5
    assert actions(events) == ["final approach"]


def test_a_stall_farther_out_takes_a_route():
    new, events = step(state(best=1.0), reading(1.5), RULES, plans(Route(2.0)))
    assert new.stage == Stage.ROUTE and new.route_time == 1.5
    assert actions(events) == ["route"]
    assert events[0].reason.startswith("no progress for 1.5 s at 1.00 m")


@pytest.mark.parametrize("route", [None, Route(math.inf), Route(0.5 * ROUTE_MIN),
                                   Route(2.0, None)])
def test_a_stall_without_a_route_switches_the_escapes_on(route):
    new, events = step(state(best=1.0), reading(1.5), RULES, plans(route))
    assert new.stage == Stage.ESCAPING and actions(events) == ["escapes on"]
    assert (new.escape_best, new.escape_start) == (1.0, 1.5)
    assert new.escaped == RULES.check_period  # counted from this check


def test_the_routes_are_limited_a_run():
    s = state(best=1.0, routes=MAX_ROUTES)
    assert step(s, reading(1.5), RULES, plans(Route()))[0].stage == Stage.ESCAPING


def test_a_stall_with_the_waist_held_at_its_limit_unwinds_it_first():
    s = state(best=0.5 * FINAL_RANGE)
    r = reading(1.5, d=0.5 * FINAL_RANGE, waist=-2.6, detour=1.0)
    new, events = step(s, r, RULES, plans(Route()))
    assert new.stage == Stage.UNWIND and new.unwinds == 1 and new.route_time == 1.5
    assert actions(events) == ["unwind"]
    # Not with the goal's bearing open, the waist off its limit, or none left.
    for other, s2 in ((dataclasses.replace(r, detour=0.0), s),
                      (dataclasses.replace(r, waist=2.4), s),
                      (r, dataclasses.replace(s, unwinds=MAX_UNWINDS))):
        assert step(s2, other, RULES, plans(Route()))[0].stage == Stage.FINAL


def test_a_final_approach_stalled_again_takes_a_route_or_the_escapes():
    s = state(Stage.FINAL, best=0.2, best_time=0.0)
    assert step(s, reading(1.4, d=0.2), RULES, plans(Route())) == (s, ())
    assert step(s, reading(1.5, d=0.2), RULES, plans(Route()))[0].stage == Stage.ROUTE
    new, events = step(s, reading(1.5, d=0.2), RULES, plans())
    assert new.stage == Stage.ESCAPING and actions(events) == ["escapes on"]
    r = reading(1.5, d=0.2, waist=2.6, detour=-1.0)
    assert step(s, r, RULES, plans(Route()))[0].stage == Stage.UNWIND


# UNWIND.

def test_the_unwinding_ends_once_the_waist_points_at_the_goals_bearing():
    s = state(Stage.UNWIND, best=0.4, route_time=1.5, unwinds=1)
    assert step(s, reading(2.0, d=0.4, detour=1.0), RULES, plans()) == (s, ())
    new, events = step(s, reading(2.0, d=0.4, detour=0.0), RULES, plans())
    assert new.stage == Stage.NOMINAL and new.best == math.inf and new.best_time == 2.0
    assert actions(events) == ["unwound"]


def test_an_unwinding_that_does_not_come_round_switches_the_escapes_on():
    s = state(Stage.UNWIND, best=0.4, route_time=1.5, unwinds=1)
    new, events = step(s, reading(1.5 + 2 * RULES.patience, d=0.4, detour=1.0), RULES,
                       plans())
    assert new.stage == Stage.ESCAPING and actions(events) == ["escapes on"]
    assert "did not come round in 3.0 s" in events[0].reason


# ROUTE, the navigator's.

def on_route(**fields):
    return state(Stage.ROUTE, **{"best": 1.0, "best_time": 0.0, "route_best": 2.0,
                                 "routes": 1, "waypoint_x": 1.0, "glide_x": 1.0, **fields})


def test_a_route_is_done_at_the_goals_reach_or_off_the_routes():
    for route, why in ((Route(0.0), "within the arm's reach"),
                       (Route(1.0, None), "left the planned routes")):
        new, events = step(on_route(), reading(0.5), RULES, plans(route))
        assert new.stage == Stage.NOMINAL and new.best == math.inf
        assert actions(events) == ["route done"] and why in events[0].reason


def test_a_route_moves_its_waypoint_and_the_output_glides_after_it():
    new, events = step(on_route(), reading(0.5), RULES, plans(Route(1.9, (2.0, 1.0))))
    assert new.stage == Stage.ROUTE and events == ()
    assert (new.waypoint_x, new.waypoint_y) == (2.0, 1.0) and new.glide_time == 0.5
    assert (new.glide_x, new.glide_y) == aim(on_route(), 0.5, RULES.check_period)
    assert aim(new, 0.5, 0.1) == (new.glide_x, new.glide_y)
    x, y = aim(new, 0.6, 0.1)
    assert x == pytest.approx(2.0 + math.exp(-1.0) * (new.glide_x - 2.0))
    assert aim(new, 100.0, 0.1) == (2.0, 1.0)


def test_a_route_progresses_by_steps_of_its_progress_rule():
    assert step(on_route(), reading(0.5), RULES, plans(Route(1.97)))[0].route_time == 0.0
    new, _ = step(on_route(), reading(0.5), RULES, plans(Route(1.9)))
    assert (new.route_best, new.route_time) == (1.9, 0.5)


def test_a_stalled_route_switches_the_escapes_on_unless_the_arm_closes_in():
    new, events = step(on_route(), reading(1.5), RULES, plans(Route(2.0)))
    assert new.stage == Stage.ESCAPING and actions(events) == ["escapes on"]
    closing = on_route(best_time=1.0)
    assert step(closing, reading(1.5), RULES, plans(Route(2.0)))[0].stage == Stage.ROUTE


# TIMED, the timed motion.

def driving(motion, **fields):
    return state(Stage.TIMED, **{"best": 3.0, "best_time": 0.0,
                                 "route_best": motion.arc[-1], "routes": 1, **fields})


def test_the_timed_motion_follows_the_base_along_it():
    motion = straight_motion()
    new, events = step(driving(motion), reading(0.5, d=2.4, base=(0.6, 0.0)), RULES,
                       plans(None, motion))
    assert new.stage == Stage.TIMED and events == ()
    assert new.index == nearest_state(motion, 0, 0.6, 0.0) == 12
    assert (new.route_best, new.route_time) == (motion.arc[-1] - motion.arc[12], 0.5)


def test_the_timed_motion_is_done_within_the_arms_reach_or_at_its_end():
    motion = straight_motion()
    p = plans(None, motion)
    near = (GOAL[0] - p.reach + 1e-6, 0.0)
    for base, s in ((near, driving(motion)), ((2.0, 0.0), driving(motion, index=30))):
        new, events = step(s, reading(1.0, base=base), RULES, p)
        assert new.stage == Stage.NOMINAL and new.best == math.inf
        assert actions(events) == ["route done"]


def test_a_stalled_timed_motion_hands_the_base_back_to_the_schemas():
    motion = straight_motion()
    # Tucked after a first stall far from the motion's end (`retuck`): the next one.
    new, events = step(driving(motion, retucked=1), reading(1.5, d=3.0), RULES,
                       plans(None, motion))
    assert new.stage == Stage.NOMINAL and new.best_time == 1.5
    assert actions(events) == ["route stalled"]
    closing = driving(motion, best_time=1.0)
    assert step(closing, reading(1.5, d=3.0), RULES,
                plans(None, motion))[0].stage == Stage.TIMED


# ESCAPING, FOLLOWING, FAILED.

def escaping(stage=Stage.ESCAPING, **fields):
    base = {"best": 1.0, "best_time": 0.0, "escape_best": 1.0, "escape_start": 1.5,
            "escaped": 0.1}
    return state(stage, **{**base, **fields})


@pytest.mark.parametrize("stage", [Stage.ESCAPING, Stage.FOLLOWING])
def test_the_escapes_end_once_progress_resumes(stage):
    assert step(escaping(stage), reading(2.0, d=0.8), RULES, plans())[0].stage == stage
    new, events = step(escaping(stage), reading(2.0, d=0.7), RULES, plans())
    assert new.stage == Stage.NOMINAL and new.best_time == 2.0 and new.escaped == 0.1
    assert actions(events) == ["escapes off"]


def test_near_the_goal_the_escapes_end_once_the_distance_halves():
    s = escaping(best=0.2, escape_best=0.2)
    assert step(s, reading(2.0, d=0.11), RULES, plans())[0].stage == Stage.ESCAPING
    assert step(s, reading(2.0, d=0.09), RULES, plans())[0].stage == Stage.NOMINAL


def test_escapes_without_progress_follow_the_boundary_after_follow_after():
    s = escaping()
    t = 1.5 + FOLLOW_AFTER
    assert step(s, reading(t - 0.1), RULES, plans())[0].stage == Stage.ESCAPING
    new, events = step(s, reading(t), RULES, plans())
    assert new.stage == Stage.FOLLOWING and actions(events) == ["follow boundary"]
    assert new.escaped == pytest.approx(0.2)


@pytest.mark.parametrize("stage", [Stage.ESCAPING, Stage.FOLLOWING])
def test_the_pilot_gives_up_after_give_up_after_with_the_escapes_on(stage):
    s = escaping(stage, escape_start=19.0, escaped=RULES.give_up_after)
    new, events = step(s, reading(20.0), RULES, plans())
    assert new.stage == Stage.FAILED and actions(events) == ["gave up"]
    assert new.escaped == RULES.give_up_after  # not counted once failed
    assert step(new, reading(20.1, d=0.0), RULES, plans()) == (new, ())


def test_only_time_with_the_escapes_on_counts_toward_giving_up():
    s = escaping(escape_start=10.0)
    for _ in range(149):
        s, _ = step(s, reading(11.0), RULES, plans())
    assert s.stage == Stage.ESCAPING
    assert step(s, reading(11.0), RULES, plans())[0].stage == Stage.FAILED
    final = state(Stage.FINAL, best=0.2, best_time=0.0)
    assert step(final, reading(1.0, d=0.2), RULES, plans())[0].escaped == 0.0


def test_passed_allows_for_the_rounding_of_summed_periods():
    elapsed = 2.3 - 0.8  # 1.4999999999999998
    assert elapsed < 1.5 and passed(elapsed, 1.5)
    assert not passed(1.49, 1.5)


# PLANNING, the timed motion's search after the start.

class Search:
    """A search stand-in: done after `units` units of work, with `motion`; it
    records the budgets it is given."""

    def __init__(self, units, motion=None):
        self.units, self.result, self.budgets = units, motion, []
        self.done, self.motion = False, None

    def advance(self, budget=None):
        self.budgets.append(budget)
        self.units -= math.inf if budget is None else budget
        if self.units <= 0:
            self.done, self.motion = True, self.result
        return self.done


def planning(search, route=None):
    p = Plans(GOAL, None, None if route is None else (lambda: route), search=search)
    p.prepare()
    return p


def test_a_search_unfinished_before_the_start_holds_the_base_while_it_goes_on():
    search = Search(state_module.PRESTART_PLAN + 1, straight_motion())
    p = planning(search)
    assert search.budgets == [state_module.PRESTART_PLAN] and p.planning_at(0)
    new, events = step(state(), reading(0.0), RULES, p)
    assert new.stage == Stage.PLANNING and new.route_time == 0.0
    assert actions(events) == ["planning"]
    assert search.budgets == [state_module.PRESTART_PLAN]  # no budget at the start


def test_the_search_gets_one_budget_a_check_and_the_found_motion_is_driven():
    """Drake evaluates a check's transition twice: the second gets no budget; the
    check after the search ends starts the timed motion from its beginning."""
    motion = straight_motion()
    search = Search(state_module.PRESTART_PLAN + 2 * state_module.PLAN_BUDGET, motion)
    p = planning(search)
    s = state(Stage.PLANNING, best=3.0)
    first = step(s, reading(0.1, d=3.0), RULES, p)
    assert step(s, reading(0.1, d=3.0), RULES, p) == first
    assert first[0].stage == Stage.PLANNING and first[1] == ()
    new, events = step(first[0], reading(0.2, d=3.0), RULES, p)
    assert search.budgets[1:] == [state_module.PLAN_BUDGET] * 2
    assert new.stage == Stage.TIMED and new.index == 0 and new.routes == 1
    assert new.route_best == motion.arc[-1] and new.route_time == 0.2
    assert actions(events) == ["route"] and "after the start" in events[0].reason


def test_a_search_without_a_motion_or_too_long_hands_the_base_to_the_schemas():
    p = planning(Search(state_module.PRESTART_PLAN + 1, None))
    new, events = step(state(Stage.PLANNING, best=3.0), reading(0.1, d=3.0), RULES, p)
    assert new.stage == Stage.NOMINAL and new.best_time == 0.1
    assert actions(events) == ["planning done"]
    search = Search(math.inf)
    p = planning(search)
    s = state(Stage.PLANNING, best=3.0)
    t = 0.1 * round(stages.PLAN_PATIENCE / 0.1)
    assert step(s, reading(t - 0.1, d=3.0), RULES, p)[0].stage == Stage.PLANNING
    new, events = step(s, reading(t, d=3.0), RULES, p)
    assert new.stage == Stage.NOMINAL and actions(events) == ["planning stopped"]
    step(new, reading(t + 0.1, d=3.0), RULES, p)  # stopped at the next check
    assert not p.planning_at(round((t + 0.1) / 0.1)) and len(search.budgets) == 3


def test_the_navigator_gets_its_budget_every_check_until_it_is_ready():
    class Deferred(Route):
        def __init__(self, cells):
            super().__init__()
            self.cells, self.budgets = cells, []

        @property
        def ready(self):
            return self.cells <= 0

        def advance(self, budget=None):
            self.budgets.append(budget)
            self.cells -= math.inf if budget is None else budget
            return self.ready

    nav = Deferred(state_module.PRESTART_NAV + state_module.NAV_BUDGET)
    p = planning(None, nav)
    assert p.navigator(0) is None  # not ready: no route, no heading
    s = state(best=1.0)
    step(s, reading(0.1), RULES, p)
    step(s, reading(0.1), RULES, p)
    assert nav.budgets == [state_module.PRESTART_NAV, state_module.NAV_BUDGET]
    assert p.navigator(1) is nav and p.navigator(0) is None
    step(s, reading(0.2), RULES, p)
    assert len(nav.budgets) == 2


# What each stage does to the schemas.

def test_each_stage_sets_the_schemas():
    s = {stage: schema_settings(stage) for stage in Stage}
    assert s[Stage.ESCAPING] == stages.SchemaSettings(noise_gain=ESCAPE_NOISE,
                                                      avoid_past_gain=ESCAPE_AVOID_PAST)
    assert s[Stage.FOLLOWING] == stages.SchemaSettings(
        avoid_past_gain=ESCAPE_AVOID_PAST, goal_scale=FOLLOW_GOAL_SCALE,
        circulation_scale=FOLLOW_CIRCULATION)
    assert s[Stage.ROUTE] == stages.SchemaSettings(goal_scale=ROUTE_GOAL_SCALE,
                                                   waypoint_gain=ROUTE_GAIN)
    assert s[Stage.FINAL] == stages.SchemaSettings(repulsion_scale=FINAL_REPULSION)
    assert s[Stage.UNWIND] == stages.SchemaSettings(unwind=1.0)
    for stage in (Stage.NOMINAL, Stage.TIMED, Stage.FAILED, Stage.PLANNING):
        assert s[stage] == stages.SchemaSettings()


def test_the_state_goes_through_its_vector_unchanged():
    s = PilotState(Stage.TIMED, 0.5, 1.2, math.inf, 3.0, 0.7, 1.25, 2.0, 2, 1, 1.0,
                   2.0, 3.0, 4.0, 5.0, 17)
    back = PilotState.from_vector(s.to_vector())
    assert back == s and type(back.stage) is Stage and type(back.index) is int


# Before the run: the damping and the timed motion's slack.

def test_the_damping_is_the_scenarios_when_given_else_fast():
    given = {"drive": PiecewiseLinear([], [1.0])}
    assert choose_damping(given) == (given, "scenario damping kept: given explicitly")
    chosen, reason = choose_damping(None)
    assert reason.startswith("fast damping")
    assert {k: list(v.values) for k, v in chosen.items()} == {
        k: list(v.values) for k, v in fast_damping().items()}


def test_the_timed_slack_rises_for_the_lowest_goals():
    assert timed_slack(0.8) == timed_slack(0.6) == TIMED_SLACK
    assert TIMED_SLACK < timed_slack(0.5) < timed_slack(0.46) < TIMED_LOW_SLACK
    # At the lowest heights it leaves TIMED_RING of the reach past its inner edge.
    low = MIN_CONTACT_FREE_GOAL_HEIGHT
    assert timed_slack(low) == pytest.approx(
        horizontal_reach(low) - inner_reach(low) - TIMED_RING)
    assert timed_slack(low) < TIMED_LOW_SLACK


# The LeafSystem.

@pytest.fixture(scope="module")
def robot():
    from mmdrake.core.robot import make_robot_plant
    return make_robot_plant()[1]


def test_the_pilot_declares_every_port(robot):
    from mmdrake.pilot.supervisor import Pilot

    pilot = Pilot(PilotConfig(plan_first=False), robot, GOAL)
    inputs = {pilot.get_input_port(i).get_name(): pilot.get_input_port(i).size()
              for i in range(pilot.num_input_ports())}
    outputs = {pilot.get_output_port(i).get_name() for i in range(pilot.num_output_ports())}
    assert inputs == {"goal_distance": 1, "position": robot.nq, "threat": 1}
    assert outputs == {"noise_gain", "avoid_past_gain", "goal_scale", "circulation_scale",
                       "repulsion_scale", "unwind", "waypoint", "route_heading",
                       "base_command", "failed", "events", "configuration",
                       "configuration_gain"}


def test_the_timed_motion_is_planned_at_construction_with_plan_first(robot):
    from mmdrake.pilot.supervisor import Pilot

    calls = []

    def plan():
        calls.append(1)
        return straight_motion()

    assert Pilot(PilotConfig(plan_first=False), robot, GOAL,
                 motion_plan=plan).planned_motion is None and not calls
    pilot = Pilot(PilotConfig(), robot, GOAL, motion_plan=plan)
    assert calls == [1] and len(pilot.planned_motion.states) == 41


def _base_commands(pilot, robot):
    """The pilot simulated alone to 0.05, 0.15, 0.25 s (the base at the origin, the
    goal 3 m off): its base_command at each, and the context."""
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(pilot)
    context = simulator.get_mutable_context()
    pilot.GetInputPort("position").FixValue(context, np.zeros(robot.nq))
    pilot.GetInputPort("goal_distance").FixValue(context, [3.0])
    commands = []
    for t in (0.05, 0.15, 0.25):
        simulator.AdvanceTo(t)
        commands.append(list(pilot.GetOutputPort("base_command").Eval(context)))
    return commands, context


def test_the_pilot_holds_the_base_while_it_plans_then_drives_the_motion(robot):
    """A search that needs 2 checks' budgets after the start: the base command is
    zero rates (held, on) until the check that finds the motion, then the motion's."""
    from mmdrake.pilot.supervisor import Pilot

    search = Search(state_module.PRESTART_PLAN + 2 * state_module.PLAN_BUDGET,
                    straight_motion())
    pilot = Pilot(PilotConfig(), robot, GOAL, motion_plan=lambda: search)
    assert pilot.planned_motion is None
    commands, context = _base_commands(pilot, robot)
    assert commands[0] == commands[1] == [0.0, 0.0, 1.0]
    assert commands[2][2] == 1.0 and commands[2][1] > 0.5
    assert actions(pilot.events(context)) == ["planning", "route"]
    assert pilot.planned_motion is search.motion
    # Simulated again, the same run: what a check sees depends on its number only.
    repeat, context = _base_commands(pilot, robot)
    assert repeat == commands and actions(pilot.events(context)) == ["planning", "route"]


def test_the_events_live_in_the_context(robot):
    """Each context starts from the events given before the run; the checks append
    to it, and a new simulation starts afresh (no reset)."""
    from pydrake.systems.analysis import Simulator

    from mmdrake.pilot.supervisor import Pilot

    before = PilotEvent(0.0, "damping", "given")
    pilot = Pilot(PilotConfig(plan_first=False), robot, GOAL, initial_events=[before])
    for _ in range(2):
        simulator = Simulator(pilot)
        context = simulator.get_mutable_context()
        pilot.GetInputPort("position").FixValue(context, np.zeros(robot.nq))
        pilot.GetInputPort("goal_distance").FixValue(context, [0.2])
        assert pilot.events(context) == [before]
        simulator.AdvanceTo(1.55)
        events = pilot.events(context)
        assert events[0] == before and actions(events) == ["damping", "final approach"]
        assert events[1].time == pytest.approx(1.5)
        assert pilot.GetOutputPort("events").Eval(context) == tuple(pilot.events(context))
        assert pilot.state(context).stage == Stage.FINAL
        assert pilot.GetOutputPort("repulsion_scale").Eval(context)[0] == FINAL_REPULSION


def test_move_to_waypoint_pulls_the_base_only_with_a_gain(robot):
    from mmdrake.pilot.move_to_waypoint import MoveToWaypoint

    schema = MoveToWaypoint(robot)
    context = schema.CreateDefaultContext()
    q = np.zeros(robot.nq)
    q[robot.q_index["base_x"]], q[robot.q_index["base_y"]] = 1.0, 1.0
    schema.GetInputPort("position").FixValue(context, q)
    schema.GetInputPort("waypoint").FixValue(context, [1.0, 3.0, 0.0])
    assert len(schema.GetOutputPort("wrenches").Eval(context).source) == 0
    schema.GetInputPort("waypoint").FixValue(context, [1.0, 3.0, 2.0])
    w = schema.GetOutputPort("wrenches").Eval(context)
    assert np.allclose(w.force, [[0.0, 2.0, 0.0]])
    assert w.steer == pytest.approx(math.pi / 2)
