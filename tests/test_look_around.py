"""Sensed mode's look around before the start (issue 21): the heading cameras'
images as the wheels turn a half turn in place, in the start's map."""

import math

import numpy as np
from pydrake.systems.analysis import Simulator

from mmdrake.perception import look_around
from mmdrake.sim import sensing, session
from mmdrake.sim.builder import build_diagram
from mmdrake.tools import scenes

SENSORS = {"perception": {"source": "sensors"}}


def _on(m, obstacle) -> int:
    """How many of the map `m`'s points lie within 3 cm of a sphere's surface."""
    d = np.linalg.norm(m.points - np.asarray(obstacle.position), axis=1)
    return int((np.abs(d - obstacle.shape.radius) < 0.03).sum())


def test_the_look_around_turns_the_cameras_about_the_wheels_axis():
    built = build_diagram(scenes.make_scene(1003, 3, "spheres", SENSORS))
    root = Simulator(built.diagram).get_context()
    sg = built.scene_graph
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(root))
    ahead = look_around.images(built.systems["heading_camera"], root, query)
    astern = look_around.images(built.systems["astern_camera"], root, query)
    assert len(ahead) == len(astern) == round(math.pi / look_around.TURN_STEP)
    s = built.scenario.start
    axis = np.array([s.base_x, s.base_y])
    for k, ((_, X_a), (_, X_b)) in enumerate(zip(ahead, astern, strict=True)):
        a, b = X_a.translation(), X_b.translation()
        assert np.allclose((a[:2] + b[:2]) / 2, axis, atol=1e-9)  # opposite on the rim
        yaw = math.atan2(a[1] - axis[1], a[0] - axis[0])
        expected = s.steer + k * look_around.TURN_STEP
        assert abs(math.remainder(yaw - expected, 2 * math.pi)) < 1e-9


def test_the_start_map_has_a_sphere_beside_the_base_that_the_sonar_misses():
    """Bench spheres seed 1003: sphere_2 hangs at 0.58-0.80 m (the base's top at
    0.61 m), 0.27 m from the base, 80-90 deg off the wheels: above the upper
    ring's cone and outside both heading cameras' views. Without the look
    around the start's map had no point on it, and the base's rim, reversing
    on a curve, met it before any sensor had (by 3 cm)."""
    built = build_diagram(scenes.make_scene(1003, 3, "spheres", SENSORS))
    root = Simulator(built.diagram).get_context()
    sphere = built.scenario.obstacles[2]
    scan = built.systems["obstacle_map"].latest
    assert _on(scan, sphere) == 0 and 2 not in scan.seen
    m = sensing.look_around(built, root)
    assert _on(m, sphere) >= 10 and 2 in m.seen
    assert built.systems["obstacle_map"].latest is m
    context = built.systems["obstacle_map"].GetMyContextFromRoot(root)
    assert context.get_abstract_state(0).get_value() is m


def test_seed_1003_sensed_passes_the_sphere_at_the_base_top_without_contact():
    run = session.run_scenario(scenes.make_scene(1003, 3, "spheres", SENSORS))
    assert run.status == "reached"
    assert run.report["min_clearance"] >= 0.0
