"""Beyond the paper (issue 7): self-avoidance, escapes from local minima, the pilot.

Each escape is tried alone on top of the safety layer (velocity damper and
self-avoidance, which stop no trap) against a hand-built trap in which that layer
alone is stuck; the new defaults are tried on the three named traps.
"""

import copy

import numpy as np
import pytest

from mmdrake.sim.loading import load_scenario, scenario_from_data
from mmdrake.sim.session import run_scenario
from tests.conftest import PAPER, ROOT


def box(name, centre, size):
    return {"name": name, "shape": {"__tag__": "Box", "size": size}, "position": centre}


def cylinder(name, xy, radius, length=1.0):
    return {"name": name, "shape": {"__tag__": "Cylinder", "radius": radius,
                                    "length": length},
            "position": [xy[0], xy[1], length / 2]}


START = {"base_x": 1.0, "base_y": 2.5}
TRAPS = {
    # The three traps the issue names.
    "wall": {"goal": [4.2, 2.5, 0.6], "obstacles": [box("wall", [2.5, 2.5, 0.5],
                                                        [0.2, 2.4, 1.0])]},
    "pocket": {"goal": [4.3, 2.5, 0.6], "obstacles": [
        box("back", [3.4, 2.5, 0.5], [0.2, 2.0, 1.0]),
        box("left", [2.6, 3.4, 0.5], [1.6, 0.2, 1.0]),
        box("right", [2.6, 1.6, 0.5], [1.6, 0.2, 1.0])]},
    "behind_box": {"goal": [3.5, 2.5, 0.6], "obstacles": [box("crate", [2.8, 2.5, 0.5],
                                                              [0.6, 0.8, 1.0])]},
    # A pillar right on the path: a symmetric stop.
    "head_on": {"goal": [4.5, 2.5, 0.6], "obstacles": [cylinder("pillar", [2.7, 2.5],
                                                                0.35)]},
    # A wide pillar a little off the path: steering settles where the drive gets
    # nothing (the dead stop of the issue).
    "off_path": {"goal": [4.5, 2.5, 0.6], "obstacles": [cylinder("pillar", [2.7, 2.7],
                                                                 0.5)]},
}

# The threshold and gain of the paper's runs (scenarios/fig*.yaml). The traps were
# built for these fields; the defaults' gentler, wider field and the steering
# feed-forward drive past some of them (off_path, the blind sector below).
PAPER_FIELD = {"gain": 3.0, "influence": 0.3}

# The safety layer alone: the paper's schemas as its runs use them, with the
# velocity damper and self-avoidance, every escape off. Scenario sections.
SAFE = {"controller": {"avoid_obstacles": PAPER_FIELD},
        "extensions": {"force_steering": 0.0, "sliding": False, "circulation": 0.0,
                       "joint_limits": 0.0},
        "pilot": {"enabled": False}}


def merge(a, b):
    out = copy.deepcopy(a)
    for k, v in b.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k),
                                                                         dict) else v
    return out


def run_trap(trap, overrides, duration=40.0):
    """The trap with `overrides`: scenario sections (method, controller,
    extensions, pilot) merged over it."""
    data = {"start": START, "duration": duration, "stop": {"stuck_time": 8.0},
            **copy.deepcopy(TRAPS[trap])}
    return run_scenario(scenario_from_data(merge(data, overrides), trap))


@pytest.mark.parametrize("trap,escape", [
    ("off_path", {"extensions": {"force_steering": 2.0}}),
    ("head_on", {"extensions": {"circulation": 1.0}}),
    ("head_on", {"controller": {"noise": {"gain": 1.0}}}),
    ("head_on", {"controller": {"avoid_past": {"gain": 1.0}}}),
    ("behind_box", {"extensions": {"circulation": 1.0}}),
])
def test_each_escape_turns_a_trap_from_stuck_to_reached(trap, escape):
    before = run_trap(trap, SAFE)
    after = run_trap(trap, merge(SAFE, escape))
    assert before.status == "stuck", before.report
    assert after.status == "reached", after.report
    assert after.report["min_clearance"] > 0.0


@pytest.mark.parametrize("trap", ["wall", "pocket", "behind_box"])
def test_the_defaults_get_out_of_the_named_traps(trap):
    paper = run_trap(trap, {"method": "paper"})
    default = run_trap(trap, {})
    assert paper.status == "stuck"
    assert default.status == "reached", default.report
    assert default.report["min_clearance"] > 0.0
    assert default.report["min_self_clearance"] > 0.0


# The reactive pilot without circulation, to try one of its reconfigurations: its
# escapes (noise, avoid-past, boundary following) are constants of the pilot now,
# not scenario fields, so they stay on.
NEUTERED = {"extensions": {"circulation": 0.0}, "pilot": {"plan_first": False}}


def without_the_pilot():
    """Overrides that leave the pilot out of the diagram but keep its choice of
    damping (supervisor.fast_damping, given explicitly): the runs with and without
    differ in the pilot's reconfigurations alone."""
    from mmdrake.pilot.damping_choice import fast_damping

    damping = {name: {"distances": f.distances.tolist(), "values": f.values.tolist()}
               for name, f in fast_damping().items()}
    return {"pilot": {"enabled": False}, "controller": {"damping": damping}}


def actions(result):
    return [e["action"] for e in result.report["pilot_events"]]


def reached_only_with(data, name, without):
    """Runs `data` with the overrides `without` (scenario sections: the part under
    test switched off) and as given; asserts the first misses the goal and the
    second reaches it, and returns the second."""
    off = run_scenario(scenario_from_data(merge(data, without), name))
    on = run_scenario(scenario_from_data(data, name))
    assert off.status != "reached", off.report
    assert on.status == "reached", on.report
    return on


def test_a_planned_route_gets_out_of_the_pocket(monkeypatch):
    """The navigator's route (the pilot's planner) alone turns the U-shaped pocket
    from stuck to reached, before any escape, contact-free; the defaults need it
    there: without routes (the pilot's MAX_ROUTES at 0), noise, avoid-past and
    boundary following give up in the pocket."""
    from mmdrake.pilot import stages

    without = run_trap("pocket", merge(NEUTERED, without_the_pilot()))
    route = run_trap("pocket", NEUTERED)
    assert without.status == "stuck", without.report
    assert route.status == "reached", route.report
    assert actions(route)[1:3] == ["route", "route done"]
    assert "escapes on" not in actions(route)
    assert route.report["min_clearance"] > 0.0
    default = run_trap("pocket", {})
    with monkeypatch.context() as m:
        m.setattr(stages, "MAX_ROUTES", 0)
        escapes_only = run_trap("pocket", {})
    assert escapes_only.status == "stuck", escapes_only.report
    assert "route" not in actions(escapes_only)
    assert actions(escapes_only)[-1] == "gave up"
    assert default.status == "reached", default.report
    assert "route" in actions(default)
    assert default.report["min_clearance"] > 0.0


def test_the_final_approach_reaches_a_goal_low_beside_the_base():
    """A goal 0.47 m high: self-avoidance and joint-limit avoidance hold the arm a
    few centimetres off it; the pilot's final approach relaxes them and the
    velocity damper alone keeps the arm off the base."""
    data = {"start": {"base_x": 2.5, "base_y": 2.5}, "goal": [3.0, 2.5, 0.47],
            "duration": 20.0}
    final = reached_only_with(merge(data, NEUTERED), "low", without_the_pilot())
    assert "final approach" in actions(final) and "escapes on" not in actions(final)
    assert np.all(final.trajectory["self_clearance"] > 0.0)


# A goal low beside a box face, with two cylinders behind the box (suite scene
# floor s62, K = 3): the arm stalls 0.13 m off the goal, the box's field against
# the goal's pull, and the pilot makes its final approach.
BESIDE_BOX = {
    "start": {"base_x": 4.6559, "base_y": 5.4866, "steer": 1.7637, "waist": -0.6,
              "shoulder": 0.15, "elbow": 0.3, "wrist_tilt": 0.3},
    "goal": [4.2086, 3.4722, 0.5539], "room": {"size": [8.0, 8.0]},
    "obstacles": [
        {"name": "post", "shape": {"__tag__": "Cylinder", "radius": 0.1072,
                                   "length": 0.8827}, "position": [4.0774, 4.7312, 0.4414]},
        {"name": "box", "shape": {"__tag__": "Box", "size": [0.3679, 0.4631, 0.5248]},
         "position": [4.3659, 3.8921, 0.2624]},
        {"name": "drum", "shape": {"__tag__": "Cylinder", "radius": 0.1749,
                                   "length": 0.4979}, "position": [4.5001, 4.4055, 0.249]}],
    "pilot": {"plan_first": False}}  # the reactive base's stall


def test_the_final_approach_keeps_the_base_by_a_goal_beside_a_box():
    """The final approach scales the circulation with the repulsion it turns: at
    full strength against the scaled fields it drove the base 1.4 m round the box,
    away from the goal, and the pilot gave up. Now the base stays by the goal and
    the arm reaches it, clear of the box and of the base."""
    result = run_scenario(scenario_from_data(BESIDE_BOX, "beside_box"))
    assert result.status == "reached", result.report
    events = result.report["pilot_events"]
    start = [e["time"] for e in events if e["action"] == "final approach"]
    assert start and "gave up" not in actions(result)
    q = result.trajectory["q"][int(round(start[0] / 0.01)):]
    base_to_goal = np.linalg.norm(q[:, :2] - np.array(BESIDE_BOX["goal"][:2]), axis=1)
    assert base_to_goal.max() < base_to_goal[0] + 0.05
    assert result.report["min_clearance"] > 0.0
    assert result.report["min_self_clearance"] > 0.0


# Spheres round a goal behind the arm's blind sector: the base brushes past and
# the waist, pulled the short way, winds into its limit (suite scene s11, K = 3,
# with the paper runs' field and the circulation going the goal's way round; the
# defaults reach it without unwinding).
BLIND = {"start": {"base_x": 1.7714, "base_y": 3.9957, "steer": 0.6377,
                   "waist": -0.6, "shoulder": 0.15, "elbow": 0.3, "wrist_tilt": 0.3},
         "goal": [0.5234, 2.3241, 0.8641], "room": {"size": [8.0, 8.0]},
         "obstacles": [
             {"name": n, "shape": {"__tag__": "Sphere", "radius": r}, "position": p}
             for n, r, p in (("s0", 0.1422, [1.3051, 3.2314, 1.2913]),
                             ("s1", 0.1189, [0.857, 2.4971, 0.9585]),
                             ("s2", 0.1548, [0.9093, 3.2762, 1.2095]))],
         "controller": {"avoid_obstacles": PAPER_FIELD},
         "extensions": {"circulation_sense": "goal"}, "pilot": {"plan_first": False}}


def test_unwinding_brings_the_waist_round_the_long_way():
    on = reached_only_with(BLIND, "blind", {"extensions": {"unwind": 0.0}})
    assert actions(on)[1:3] == ["unwind", "unwound"]
    waist = on.built.robot.q_index["waist"]
    travel = np.ptp(on.trajectory["q"][:, waist])
    assert travel > np.pi  # it went the long way round
    assert on.report["min_clearance"] > 0.0


# A goal just beyond a tall crate (mixed-family suite scene s51, K = 1): the base
# goes round the crate and the arm, reaching back over the top (shoulder < 0),
# winds the waist into its limit, when the circulation goes the goal's way round
# (with the default, the route's way round, it is reached without unwinding). The
# base is reactive, as before the pilot's timed motion (damper 3, the arm's damping
# 0.3 everywhere): with the arm reaching out later, as by default, the trap does
# not close.
BEHIND_OVER = {"start": {"base_x": 6.6546, "base_y": 2.8428, "steer": -1.54,
                         "waist": -0.6, "shoulder": 0.15, "elbow": 0.3,
                         "wrist_tilt": 0.3},
               "goal": [6.053, 5.442, 0.5084], "room": {"size": [8.0, 8.0]},
               "obstacles": [box("crate", [5.8505, 4.8795, 0.599],
                                 [0.4768, 0.431, 1.198])],
               "extensions": {"circulation_sense": "goal", "velocity_damper": 3.0},
               "pilot": {"plan_first": False},
               "controller": {"damping": {"steer": {"values": [0.5]},
                                          "drive": {"values": [0.4]},
                                          **{j: {"values": [0.3]} for j in (
                                              "waist", "shoulder", "elbow",
                                              "wrist_tilt", "wrist_twist")}}}}


def test_unwinding_counts_an_arm_reaching_back_over_the_top():
    on = reached_only_with(BEHIND_OVER, "over", {"extensions": {"unwind": 0.0}})
    assert "unwind" in actions(on)
    shoulder = on.built.robot.q_index["shoulder"]
    assert on.trajectory["q"][:, shoulder].min() < 0.0  # it did reach back
    assert on.report["min_clearance"] > 0.0


def test_self_avoidance_keeps_a_low_goal_near_the_base_contact_free():
    data = {"start": {"base_x": 2.5, "base_y": 2.5}, "goal": [3.0, 2.5, 0.47],
            "duration": 20.0}
    paper = run_scenario(scenario_from_data({**data, "method": "paper"}, "low"))
    default = run_scenario(scenario_from_data(data, "low"))
    assert paper.report["min_self_clearance"] < 0.0  # the arm touches the base
    assert default.status == "reached"
    assert default.report["min_self_clearance"] > 0.0
    assert np.all(default.trajectory["self_clearance"] > 0.0)


def test_joint_limit_avoidance_keeps_the_waist_off_its_limit():
    data = {"start": {"base_x": 2.5, "base_y": 2.5, "waist": 2.6, "shoulder": 0.8,
                      "elbow": 0.6}, "goal": [2.0, 1.9, 0.8], "duration": 20.0}
    runs = {gain: run_scenario(scenario_from_data(
        {**data, "extensions": {"joint_limits": gain, "unwind": 0.0},
         "pilot": {"enabled": False}}, "waist"))
        for gain in (0.0, 0.5)}
    r = runs[0.5].built.robot
    i = r.q_index["waist"]
    upper = r.q_upper[i]
    assert runs[0.0].trajectory["q"][:, i].max() == pytest.approx(upper)  # wound in
    assert runs[0.5].trajectory["q"][:, i].max() < upper - 0.05
    assert runs[0.5].status == "reached"


def test_the_pilot_reports_failure_for_an_unreachable_goal():
    """A goal inside a closed ring of crates: the pilot tries its escapes, then ends
    the run with a clear failure well before the time limit."""
    ring = [box(f"c{i}", [3.0 + dx, 2.5 + dy, 0.5], [0.4, 0.4, 1.0])
            for i, (dx, dy) in enumerate([(-0.6, -0.6), (-0.6, 0.0), (-0.6, 0.6),
                                          (0.0, 0.6), (0.6, 0.6), (0.6, 0.0),
                                          (0.6, -0.6), (0.0, -0.6)])]
    data = {"start": START, "goal": [3.0, 2.5, 0.6], "obstacles": ring,
            "duration": 60.0}
    r = run_scenario(scenario_from_data(data, "ring"))
    assert r.status == "stuck"
    assert "pilot gave up" in r.report["failure"]
    assert r.report["stopped_at"] < 40.0
    actions = [e["action"] for e in r.report["pilot_events"]]
    assert actions[0] == "damping" and "escapes on" in actions
    assert actions[-1] == "gave up"
    assert r.report["min_clearance"] > 0.0


def test_the_pilot_gives_up_on_a_goal_too_low_for_the_arm():
    """A goal just below the lowest height the arm reaches without touching the base,
    in open floor: the base gets there (the timed motion planned before the start),
    the arm stalls a few centimetres short. The pilot plans no route after the
    stall (the base is at the goal's reach already: a route shorter than
    `route_min` would end where it began) and gives up cleanly."""
    data = {"start": START, "goal": [2.6, 2.5, 0.43], "obstacles": [],
            "duration": 40.0}
    # `mmdrake run` refuses such a goal (issue 18); the API lets it stand on demand.
    r = run_scenario(scenario_from_data(data, "too_low", allow_unreachable=True))
    assert r.status == "stuck"
    assert "pilot gave up" in r.report["failure"]
    assert r.report["stopped_at"] < 30.0
    actions = [e["action"] for e in r.report["pilot_events"]]
    assert actions[:2] == ["damping", "route"] and actions.count("route") == 1
    assert actions[-1] == "gave up"
    assert r.report["min_self_clearance"] > 0.0


def test_a_goal_just_above_the_lowest_height_is_reached_clear_of_the_base():
    """A goal at 0.449 m, 4 mm above the lowest contact-free height (held-out
    suite scene s1001, K = 0), reached only with the wrist a few millimetres from
    the base: the damper keeps its SELF_MARGIN (3 mm) between the robot's own
    parts and the arm gets there."""
    from mmdrake.extensions.velocity_damper import SELF_MARGIN

    data = {"start": {"base_x": 4.6756, "base_y": 1.0942, "steer": -1.9623,
                      "waist": -0.6, "shoulder": 0.15, "elbow": 0.3, "wrist_tilt": 0.3},
            "goal": [6.4564, 2.993, 0.4493], "room": {"size": [8.0, 8.0]},
            "pilot": {"plan_first": False}}
    r = run_scenario(scenario_from_data(data, "just_above"))
    assert SELF_MARGIN == 0.003
    assert r.status == "reached", r.report
    assert 0.0 < r.report["min_self_clearance"] < 0.01


def test_method_paper_runs_exactly_as_published():
    """`method: paper` ignores every beyond-the-paper field: fig5 with all of them
    switched on (every extension, the pilot) still gives the published method's
    trajectory, bit for bit, from a diagram without their systems."""
    from mmdrake.sim import config as sc

    plain = load_scenario(PAPER["fig5"])
    loaded = load_scenario(PAPER["fig5"])
    loaded.extensions = sc.ExtensionsConfig(
        force_steering=2.0, sliding=True, velocity_damper=3.0, avoid_self=3.0,
        joint_limits=0.5, circulation=1.0, circulation_sense="goal", standoff=1.0,
        unwind=1.0)
    loaded.pilot = sc.PilotConfig(enabled=True, plan_first=True)
    assert sc.paper_method(loaded) and not sc.pilot_on(loaded)
    a, b = run_scenario(plain), run_scenario(loaded)
    assert set(b.built.systems) == set(a.built.systems)
    assert b.built.pilot is None
    assert a.status == "reached"
    for key in a.trajectory:
        assert np.array_equal(a.trajectory[key], b.trajectory[key]), key


def test_the_pilot_pocket_scenario_file():
    """scenarios/pilot_pocket.yaml: the paper's method is stuck in the pocket; the
    default's pilot plans a route out and reaches the goal, contact-free."""
    s = load_scenario(ROOT / "scenarios" / "pilot_pocket.yaml")
    default = run_scenario(s)
    s.method = "paper"
    paper = run_scenario(s)
    assert paper.status == "stuck"
    assert default.status == "reached", default.report
    assert "route" in actions(default)
    assert default.report["min_clearance"] > 0.0
    assert default.report["min_self_clearance"] > 0.0


# A fence across the path, long on the goal's side and short on the other.
FENCE = {"start": {"base_x": 1.0, "base_y": 2.5}, "goal": [4.5, 2.9, 0.7],
         "room": {"size": [6.0, 6.0]}, "duration": 30.0,
         "obstacles": [box("fence", [2.6, 3.4, 0.5], [0.3, 2.8, 1.0])]}


def test_following_a_route_steers_without_reversals():
    """The navigator's waypoint moves in steps, at the pilot's checks; the pilot's
    waypoint output glides after it, so while the route is followed the steering
    command never flips from one half of its range to the other from one step to
    the next (an output that stepped with it did so 16 times in this run). The
    route's start, a change of plan, is left out."""
    run = run_scenario(load_scenario(ROOT / "scenarios" / "pilot_pocket.yaml"))
    events = {e["action"]: e["time"] for e in run.report["pilot_events"]}
    assert run.status == "reached" and {"route", "route done"} <= set(events)
    t = run.trajectory["t"]
    steer = run.trajectory["rates"][:, 0]
    half = 0.5 * run.built.robot.rate_limits[0]
    flips = ((np.abs(steer[1:]) > half) & (np.abs(steer[:-1]) > half)
             & (np.sign(steer[1:]) != np.sign(steer[:-1])))
    during = (t[1:] > events["route"] + 0.05) & (t[1:] < events["route done"])
    assert during.sum() > 300  # the route is followed for seconds
    assert not (flips & during).any(), t[1:][flips & during]


def test_circulation_goes_round_the_way_the_route_goes():
    """The fence spans y 2.0-4.8 and the goal is at y 2.9: the goal's side sends
    the base over the long end; the planned route's side, the default, goes round
    the short end below, sooner, and with no escapes."""
    runs = {}
    for sense in ("goal", "route"):
        data = {**FENCE, "extensions": {"circulation_sense": sense},
                "pilot": {"plan_first": False}}
        runs[sense] = r = run_scenario(scenario_from_data(data, sense))
        assert r.status == "reached", r.report
        assert r.report["min_clearance"] > 0.0
    goal_y, route_y = (runs[k].trajectory["q"][:, runs[k].built.robot.q_index["base_y"]]
                       for k in ("goal", "route"))
    assert goal_y.max() > 4.8  # over the long end
    assert route_y.min() < 2.0 and route_y.max() < 3.0  # round the short end
    assert "escapes on" not in actions(runs["route"])
    assert (runs["route"].report["time_to_goal"]
            < runs["goal"].report["time_to_goal"] - 1.0)


class _StraightRoute:
    """A navigator stand-in: the base 1 m (cost-to-go) from the goal's reach, the
    waypoint fixed ahead, whatever the base does."""

    def cost_at(self, x, y):
        return 1.0

    def waypoint(self, x, y, lookahead=1.0):
        return np.array([x + 1.0, y])


def _pilot_actions(goal_distance, duration=4.0, navigator=_StraightRoute, **config):
    """The pilot alone (by default its route planned first and never shortening),
    the end effector's distance to the goal given as a function of time."""
    from pydrake.systems.analysis import Simulator

    from mmdrake.core.robot import make_robot_plant
    from mmdrake.pilot.supervisor import Pilot
    from mmdrake.sim.config import PilotConfig

    _, robot = make_robot_plant()
    config = {"plan_first": navigator is not None, **config}
    pilot = Pilot(PilotConfig(**config), robot, [3.0, 0.0, 0.6], navigator=navigator)
    simulator = Simulator(pilot)
    context = simulator.get_mutable_context()
    pilot.GetInputPort("position").FixValue(context, np.zeros(robot.nq))
    for t in np.arange(0.0, duration, 0.1):
        pilot.GetInputPort("goal_distance").FixValue(context, [goal_distance(t)])
        simulator.AdvanceTo(t + 0.05)
    return [e.action for e in pilot.events(simulator.get_context())]


def test_a_route_is_not_abandoned_while_the_end_effector_still_closes_in():
    """A route whose cost-to-go stops falling is left for the escapes after the
    patience (1.5 s), unless the end effector is still getting nearer the goal:
    then the arm is finishing the reach from where the base stands, and noise would
    only carry it off (held-out scene spheres K = 3 seed 1092 was lost that way)."""
    assert _pilot_actions(lambda t: 1.0)[-1] == "escapes on"
    assert _pilot_actions(lambda t: 1.0 - 0.2 * t) == ["route"]


def test_a_final_approach_closing_in_slowly_is_not_given_up():
    """Only time with the escapes on counts toward giving up: a final approach that
    keeps closing in, however slowly (here 8 mm/s from 0.2 m), runs on past the
    15 s the escapes get."""
    actions = _pilot_actions(lambda t: 0.2 if t < 1.5 else 0.2 - 0.008 * (t - 1.5),
                             duration=22.0, navigator=None)
    assert actions == ["final approach"]


def test_the_escapes_end_on_progress_near_the_goal():
    """Escapes switched on 0.2 m from the goal end once the distance halves: the
    fixed 0.25 m of progress that ends them farther out cannot happen there."""
    actions = _pilot_actions(lambda t: 0.2 if t < 5.0 else 0.08, duration=6.0,
                             navigator=None)
    assert actions == ["final approach", "escapes on", "escapes off"]
    assert _pilot_actions(lambda t: 0.2, duration=6.0,
                          navigator=None)[-1] == "escapes on"
