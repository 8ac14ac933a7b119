"""Moving obstacles (issue 21): their poses in SceneGraph, their validation, the
avoid-moving-obstacle schema, the velocity damper's relative velocity, the
pilot's hand-back, the report's counters and a crossing person."""

import copy

import numpy as np
import pytest

from mmdrake.extensions.avoid_moving_obstacle import HORIZON, MARGIN
from mmdrake.pilot.stages import RESUME_AFTER, schema_settings, step
from mmdrake.pilot.state import PilotState, Reading, Stage
from mmdrake.sim import config as sc
from mmdrake.sim import loading
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.obstacle_motion import ObstacleTrajectory
from mmdrake.sim.session import moving_contact_fields, run_scenario
from mmdrake.tools import people, scenes
from mmdrake.tools.reachability import obstacles_of
from tests.test_pilot_stages import RULES, plans, straight_motion

PERSON = {"__tag__": "Cylinder", "radius": 0.25, "length": 1.7}


def scenario(obstacles, **fields):
    data = {"name": "moving", "start": {"base_x": 1.0, "base_y": 2.5},
            "goal": [4.2, 2.5, 0.6], "room": {"size": [5.0, 5.0]}, "duration": 10.0,
            "obstacles": obstacles, **fields}
    return loading.scenario_from_data(copy.deepcopy(data), source="s.yaml")


def person(position, **motion):
    return {"name": "person", "shape": PERSON, "position": list(position), **motion}


def distances_to(built, name, t):
    """The smallest robot-obstacle signed distance to obstacle `name` at time t."""
    context = built.diagram.CreateDefaultContext()
    context.SetTime(t)
    sg = built.scene_graph.GetMyContextFromRoot(context)
    query = built.scene_graph.get_query_output_port().Eval(sg)
    return min(p.distance for p in query.ComputeSignedDistancePairwiseClosestPoints(10.0)
               if name in (built.obstacle_names.get(p.id_A),
                           built.obstacle_names.get(p.id_B)))


def test_the_pose_source_moves_the_geometry_as_its_velocity_says():
    built = build_diagram(scenario([person([3.5, 2.5, 0.85], velocity=[-0.3, 0.0, 0.0])]))
    d0, d2 = distances_to(built, "person", 0.0), distances_to(built, "person", 2.0)
    assert d2 == pytest.approx(d0 - 0.6, abs=1e-9)
    assert built.systems["moving_obstacles"].index  # its geometry is named
    assert set(built.obstacle_names.values()) == {"person"}


def test_a_path_is_piecewise_linear_and_held_at_its_ends():
    path = {"times": [1.0, 3.0, 4.0], "positions": [[3.5, 1.0, 0.85], [3.5, 3.0, 0.85],
                                                    [4.5, 3.0, 0.85]]}
    s = scenario([person([0, 0, 0], path=path)])
    ob = s.obstacles[0]
    assert ob.position == [3.5, 1.0, 0.85]  # set from the path
    tr = ObstacleTrajectory(ob)
    assert tr.position(0.0).tolist() == [3.5, 1.0, 0.85]
    assert tr.position(2.0).tolist() == [3.5, 2.0, 0.85]
    assert tr.position(3.5).tolist() == [4.0, 3.0, 0.85]
    assert tr.position(9.0).tolist() == [4.5, 3.0, 0.85]
    assert tr.velocity(2.0).tolist() == [0.0, 1.0, 0.0]
    assert tr.velocity(0.5).tolist() == tr.velocity(4.0).tolist() == [0.0, 0.0, 0.0]
    built = build_diagram(s)
    assert distances_to(built, "person", 4.0) == distances_to(built, "person", 9.0)
    assert distances_to(built, "person", 0.0) == distances_to(built, "person", 1.0)


@pytest.mark.parametrize("motion, where", [
    (dict(velocity=[0.1, 0, 0], path={"times": [0, 1], "positions": [[3, 1, 0.85]] * 2}),
     "obstacles[0].path: give a velocity or a path, not both"),
    (dict(velocity=[3.0, 1.0, 0.0]), "obstacles[0].velocity: 3.16228 m/s is faster"),
    (dict(velocity=[0.1, 0.0]), "obstacles[0].velocity: needs 3 numbers"),
    (dict(path={"times": [0, 2, 1], "positions": [[3, 1, 0.85]] * 3}),
     "obstacles[0].path.times[2]: must be after the one before"),
    (dict(path={"times": [0], "positions": [[3, 1, 0.85]]}),
     "obstacles[0].path.times: needs 2 to 1000 times"),
    (dict(path={"times": [0, 1], "positions": [[3, 1, 0.85]]}),
     "obstacles[0].path.positions: needs one position a time"),
    (dict(path={"times": [0, 1], "positions": [[3, 1, 0.85], [3, 9, 0.85]]}),
     "obstacles[0].path.positions[1]: (3, 9) is outside the room"),
    (dict(path={"times": [0, 1], "positions": [[3, 1, 0.85], [3, 4.5, 0.85]]}),
     "obstacles[0].path: 3.5 m/s from 0 s to 1 s is faster than 3 m/s"),
])
def test_bad_motion_is_one_line_naming_the_file_and_field(motion, where):
    with pytest.raises(sc.ScenarioError) as e:
        scenario([person([3.0, 1.0, 0.85], **motion)])
    assert str(e.value).startswith(f"s.yaml: {where}")
    assert "\n" not in str(e.value)


def test_dynamic_mode_refuses_moving_obstacles():
    with pytest.raises(sc.ScenarioError, match=r"^s.yaml: obstacles\[0\].velocity: "
                       "moving obstacles are not supported in dynamic mode"):
        scenario([person([3.0, 1.0, 0.85], velocity=[0.1, 0, 0])],
                 dynamics={"enabled": True})


def _schema():
    built = build_diagram(scenario([person([3.5, 2.5, 0.85], velocity=[-0.3, 0, 0])]))
    return built.systems["avoid_moving_obstacle"]


def test_the_schema_repels_what_approaches_more_the_sooner_it_would_touch():
    schema = _schema()
    n = np.array([-1.0, 0.0, 0.0])  # the robot to the obstacle's -x side
    toward, away = np.array([-0.4, 0.0, 0.0]), np.array([0.4, 0.0, 0.0])
    threat, push = schema.push(0.5, n, toward)
    assert threat == pytest.approx(1.0 - (0.5 - MARGIN) / 0.4 / HORIZON)
    assert push[0] < 0.0  # away from the obstacle
    assert schema.push(0.5, n, away) == (0.0, pytest.approx(np.zeros(2)))
    faster, _ = schema.push(0.5, n, 2.0 * toward)
    nearer, _ = schema.push(0.3, n, toward)
    assert faster > threat and nearer > threat
    assert schema.push(2.0, n, toward)[0] == 0.0  # 5 s to contact: beyond the horizon


def test_the_push_leaves_the_obstacles_way_rather_than_run_ahead_of_it():
    schema = _schema()
    # A person walking +x, the robot ahead of it and a little to its left (+y).
    n = np.array([0.96, 0.28, 0.0])
    _, push = schema.push(0.4, n, np.array([0.5, 0.0, 0.0]))
    assert push[1] > abs(push[0]) > 0.0


def test_the_schema_through_the_diagram_sees_approach_not_distance_alone():
    forces = []
    for vx in (-0.4, 0.4):  # the same place, walking at the robot or away
        built = build_diagram(scenario([person([2.3, 2.5, 0.85], velocity=[vx, 0, 0])]))
        schema = built.systems["avoid_moving_obstacle"]
        context = schema.GetMyContextFromRoot(built.diagram.CreateDefaultContext())
        w = schema.GetOutputPort("wrenches").Eval(context)
        threat = schema.GetOutputPort("threat").Eval(context)[0]
        forces.append((w.force.sum(axis=0), threat))
    (f_in, threat_in), (f_out, threat_out) = forces
    assert f_in[0] < -0.1 and threat_in > 0.0  # pushed back, away from it
    assert np.allclose(f_out, 0.0) and threat_out == 0.0


def test_the_velocity_damper_counts_the_obstacles_approach():
    built = build_diagram(scenario([person([1.7, 2.5, 0.85], velocity=[0, 0, 0])]))
    damper = built.systems["velocity_damper"]
    context = built.diagram.CreateDefaultContext()
    prox = built.avoid.GetOutputPort("proximity").Eval(
        built.avoid.GetMyContextFromRoot(context))
    assert len(prox) and prox.obstacle[0] == "person"
    q = built.start_positions()
    rates = np.zeros(7)
    rates[1] = 1.0  # driving along +x (steer 0), at the person
    still = damper.scale(q, rates, prox, np.zeros(3))
    assert still == damper.scale(q, rates, prox)  # at rest: as a static obstacle
    d = min(prox.distance)
    allowed = 6.0 * (d - 0.01)
    assert 0.0 < still < 1.0
    for u in (0.05, 0.1):  # the person walks at the robot at u m/s
        k = damper.scale(q, rates, prox, np.array([-u, 0.0, 0.0]))
        assert k == pytest.approx(still * (allowed - u) / allowed, rel=1e-9)
    assert damper.scale(q, rates, prox, np.array([0.3, 0.0, 0.0])) > still  # receding


def timed(**fields):
    return PilotState(Stage.TIMED, best=3.0, routes=1, route_best=2.0, **fields)


def reading(t, threat=0.0, base=(0.6, 0.0)):
    return Reading(time=t, goal_distance=2.4, base=base, waist=0.0, detour=0.0,
                   threat=threat)


def test_the_timed_motion_yields_the_base_while_a_moving_obstacle_approaches():
    motion = straight_motion()
    p = plans(None, motion)
    new, events = step(timed(), reading(1.0, threat=0.3), RULES, p)
    assert new.stage == Stage.YIELD and new.route_time == 1.0
    assert [e.action for e in events] == ["yield"]
    assert schema_settings(Stage.YIELD) == schema_settings(Stage.NOMINAL)
    # Still approaching: held in YIELD, the time it last did noted.
    new, events = step(new, reading(1.5, threat=0.1), RULES, p)
    assert new.stage == Stage.YIELD and new.route_time == 1.5 and events == ()
    # Nothing approaching, but not for long enough yet.
    quiet, events = step(new, reading(1.5 + RESUME_AFTER / 2), RULES, p)
    assert quiet.stage == Stage.YIELD and events == ()
    # Then resumed from the state nearest the base (pushed back to x = 0.3).
    new, events = step(quiet, reading(1.5 + RESUME_AFTER, base=(0.3, 0.0)), RULES, p)
    assert new.stage == Stage.TIMED and [e.action for e in events] == ["resume"]
    assert new.index == 6 and new.route_time == new.best_time == 1.5 + RESUME_AFTER


def test_the_pilot_plans_on_the_static_obstacles_only():
    """A person standing on the straight line at the start blocks no plan: the
    pilot's timed motion is the one planned without it; static, it does."""
    box = {"name": "box", "shape": {"__tag__": "Box", "size": [0.4, 0.4, 1.0]},
           "position": [2.6, 2.5, 0.5]}
    moving = build_diagram(scenario([box | {"velocity": [0.0, 0.3, 0.0]}]))
    static = build_diagram(scenario([box]))
    empty = build_diagram(scenario([]))
    plan = moving.pilot.planned_motion.states
    assert np.array_equal(plan, empty.pilot.planned_motion.states)
    assert not np.array_equal(plan, static.pilot.planned_motion.states)


def test_the_report_counts_contacts_with_moving_obstacles_standing_still_apart():
    # The robot holds still (no pull, no repulsion): a person walks through it.
    still = scenario([person([1.0, 4.4, 0.85], velocity=[0.0, -1.0, 0.0])],
                     method="paper", controller={
                         "move_to_goal": {"gain": 0.0, "steer_gain": 0.0},
                         "avoid_obstacles": {"gain": 0.0, "steer_gain": 0.0}},
                     duration=5.0)
    report = run_scenario(still).report
    assert report["moving_obstacle_contacts"] == 1  # counted once, however long
    assert report["moving_obstacle_contacts_standing"] == 1
    assert report["moving_obstacle_contacts_moving"] == 0
    assert report["moving_obstacle_contact_log"][0]["obstacle"] == "person"
    # The robot drives into a moving obstacle that stands (velocity zero).
    drives = scenario([person([2.6, 2.5, 0.85], velocity=[0.0, 0.0, 0.0])],
                      method="paper", controller={"avoid_obstacles": {"gain": 0.0}},
                      duration=5.0)
    report = run_scenario(drives).report
    assert report["moving_obstacle_contacts_moving"] >= 1
    assert report["min_clearance"] < 0.0
    assert moving_contact_fields([])["moving_obstacle_contacts"] == 0
    assert "moving_obstacle_contacts" not in run_scenario(scenario([])).report


def test_a_person_crossing_at_the_robot_is_let_by_without_contact():
    """The people family's seed 2: a person at 0.56 m/s timed to meet the robot;
    the timed motion yields and resumes, the goal is reached untouched."""
    data = scenes.scene_data(2, 1, "people")
    assert people.speed_band(data) == "0.4-0.6"
    result = run_scenario(scenes.make_scene(2, 1, "people"))
    r = result.report
    assert r["status"] == "reached"
    assert r["moving_obstacle_contacts"] == 0 and r["min_clearance"] > 0.0
    assert {"yield", "resume"} <= {e["action"] for e in r["pilot_events"]}


def test_the_people_family_leaves_the_other_families_scenes_unchanged():
    assert scenes.FAMILIES[:7] == ("mixed", "spheres", "floor", "warehouse", "shelf",
                                   "doorway", "clutter")
    data = scenes.scene_data(5, 2, "people")
    walkers = [ob for ob in data["obstacles"] if ob.get("path")]
    assert len(walkers) == 2 and all(0.2 <= people.speed(ob) <= 0.6 for ob in walkers)
    assert scenes.scene_data(5, 1, "people")["obstacles"][0] == walkers[0]
    assert obstacles_of(data) == []  # none static


def _tracks(html: str, path: str) -> dict:
    """The recording's animation tracks (name -> key values) of a Meshcat path."""
    import base64
    import re

    msgpack = pytest.importorskip("msgpack")
    out = {}

    def walk(node):
        if isinstance(node, dict):
            if node.get("path") == path and "clip" in node:
                for track in node["clip"]["tracks"]:
                    out[track["name"]] = [k["value"] for k in track["keys"]]
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    for blob in re.findall(r'[",]([A-Za-z0-9+/=]{200,})"', html):
        raw = base64.b64decode(blob)
        if path.encode() in raw:
            walk(msgpack.unpackb(raw, raw=False, strict_map_key=False))
    return out


def test_the_recording_shows_the_person_walking():
    s = scenario([person([3.5, 1.0, 0.85], path={
        "times": [0.0, 2.0], "positions": [[3.5, 1.0, 0.85], [3.5, 1.6, 0.85]]})],
        duration=1.0)
    html = run_scenario(s, record=True).html
    positions = np.array(_tracks(html, "/drake/scene/person")[".position"])
    assert positions[0] == pytest.approx([3.5, 1.0, 0.85], abs=0.02)  # its first frame
    assert np.allclose(positions[:, [0, 2]], [3.5, 0.85])
    assert np.all(np.diff(positions[:, 1]) > 0) and positions[-1, 1] > 1.25
