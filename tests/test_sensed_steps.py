"""The sensed mode's work kept out of the control steps' way (issue 19's
deadline in sensed mode): the navigator's plans measured near the map's points
and spread over the pilot's checks, the renderer's first images before the start."""

import math

import numpy as np
from pydrake.systems.analysis import Simulator

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.perception.map_navigator import MEASURED, POINT_RADIUS, _Circle
from mmdrake.pilot.navigator import route_navigator
from mmdrake.sim import sensing, session
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data


def test_the_map_navigators_clearance_measured_near_its_points_plans_as_the_whole():
    """The base map measures each point's clearance only within MEASURED: the
    routes' costs and waypoints are those of the map measured everywhere."""
    rng = np.random.default_rng(5)
    for _ in range(3):
        points = [_Circle(float(x), float(y), POINT_RADIUS)
                  for x, y in rng.uniform(0.0, 8.0, (60, 2))]
        goal = [*rng.uniform(1.0, 7.0, 2), 0.6]
        whole, near = (route_navigator(points, 8.0, goal, math.pi, reach=r)
                       for r in (None, MEASURED))
        cap = MEASURED - BASE_RADIUS
        assert np.allclose(near.map.clearance, np.minimum(whole.map.clearance, cap),
                           rtol=0.0, atol=1e-12)
        assert (whole.map.clearance > cap + 0.1).sum() > 2000  # the cap reached
        assert np.array_equal(whole.cost, near.cost)
        assert np.isfinite(whole.cost).sum() > 1000
        for x, y in rng.uniform(0.5, 7.5, (40, 2)):
            a, b = whole.waypoint(x, y), near.waypoint(x, y)
            assert (a is None and b is None) or np.array_equal(a, b)


def _crate(duration=2.0):
    return scenario_from_data(dict(
        name="sensed_crate", method="default", duration=duration, seed=0,
        start=dict(base_x=1.0, base_y=1.0), goal=[3.6, 1.2, 0.6],
        room=dict(size=[5.0, 3.0]),
        obstacles=[dict(name="crate", position=[2.2, 1.9, 0.4],
                        shape={"__tag__": "Box", "size": [0.4, 0.6, 0.8]})],
        perception=dict(source="sensors")), source="test")


def test_the_warm_up_image_sees_every_obstacle_from_above():
    built = build_diagram(_crate())
    image = sensing.warm_up_cameras(built, Simulator(built.diagram).get_context())
    depth = np.asarray(image.data).reshape(image.height(), image.width())
    seen = np.isfinite(depth) & (depth > 0)
    assert seen.any() and seen.mean() < 0.05  # the crate, small in a view of the room
    # The crate's top (0.8 m) at the camera's height less its depth.
    height = 0.5 * 5.0 + 1.0 + 3.0
    assert abs(np.min(depth[seen]) - (height - 0.8)) < 0.02


def test_a_sensed_run_is_the_same_with_and_without_the_warm_up(monkeypatch):
    warm = session.run_scenario(_crate())
    monkeypatch.setattr(sensing, "warm_up_cameras", lambda built, context: None)
    cold = session.run_scenario(_crate())
    assert warm.built.systems["obstacle_map"].updates > 10
    assert np.array_equal(warm.trajectory["q"], cold.trajectory["q"])


def test_the_circulations_read_finishes_the_plan_in_progress():
    """The circulation takes its sense once, when obstacles come into range: its
    read of the route sees a plan on the latest map, the one in progress finished
    or one made (seed 604's sense from the route planned before the start took the
    forearm 9 cm into a sphere)."""
    from mmdrake.perception.map_navigator import REPLAN_UPDATES, MapNavigator
    from mmdrake.perception.voxel_map import VoxelMap
    from mmdrake.tools import scenes

    state = {"map": VoxelMap(), "updates": 0}
    nav = MapNavigator(lambda: (state["map"], state["updates"]), 5.0, [4.0, 2.5, 0.6],
                       math.pi)
    nav.advance()
    nav.refresh()
    assert nav.plans == 1  # nothing in progress: nothing done
    wall = np.array([[2.5, y, 0.3] for y in np.arange(0.0, 4.0, 0.04)])
    state.update(map=state["map"].added(wall), updates=REPLAN_UPDATES)
    nav.refresh(100)
    assert nav.plans == 1
    nav.refresh()
    assert nav.plans == 2 and nav.cost_at(1.0, 2.5) > 4.0
    # A stale map and no plan begun: one made at once.
    state.update(map=state["map"].added(wall + [0.0, 0.0, 0.1]), updates=2 * REPLAN_UPDATES)
    nav.refresh()
    assert nav.plans == 3
    run = session.run_scenario(scenes.make_scene(604, 3, "spheres",
                                                 {"perception": {"source": "sensors"}}))
    assert run.status == "reached" and run.report["min_clearance"] > 0.05


def _inside_everywhere(m, apex, bearing, half, free, start, elevation, margin):
    """The cone's test on every point of the map (the definition)."""
    v = m.points - np.asarray(apex)
    rho = np.hypot(v[:, 0], v[:, 1])
    az = (np.arctan2(v[:, 1], v[:, 0]) - bearing + math.pi) % (2 * math.pi) - math.pi
    el = np.arctan2(v[:, 2], rho)
    el_half = half if elevation is None else elevation
    r = np.hypot(rho, v[:, 2])
    return ((np.abs(az) <= half) & (np.abs(el) <= el_half) & (r < free - margin)
            & (r >= start))


def _carved_everywhere(m, *cone):
    return m.points[~_inside_everywhere(m, *cone)]


def test_a_sonar_cone_carves_what_testing_every_point_carves():
    """Carving tests only the points within the cone's range: the same map."""
    from mmdrake.perception.voxel_map import VoxelMap
    rng = np.random.default_rng(11)
    for _ in range(500):
        m = VoxelMap().added(rng.uniform(-3.0, 3.0, (int(rng.integers(1, 300)), 3)))
        args = (rng.uniform(-1.0, 1.0, 3), rng.uniform(-4.0, 4.0), rng.uniform(0.05, 0.5),
                rng.uniform(0.0, 4.0), float(rng.choice([0.0, 0.5])),
                [None, 0.3][int(rng.integers(2))], float(rng.choice([0.0, 0.04, 0.08])))
        assert np.array_equal(m.carved(*args).points, _carved_everywhere(m, *args))


def _random_cone(rng):
    from mmdrake.perception.voxel_map import Cone
    half = float(rng.choice([rng.uniform(0.05, 0.5), rng.uniform(1.3, 1.7)]))
    return Cone(rng.uniform(-1.0, 1.0, 3), rng.uniform(-4.0, 4.0), half,
                rng.uniform(0.0, 4.0), float(rng.choice([0.0, 0.5])),
                [None, 0.3][int(rng.integers(2))], float(rng.choice([0.0, 0.04, 0.08])))


def test_a_rings_edits_at_once_make_the_map_of_the_edits_one_at_a_time():
    """`VoxelMap.edited` (a map update's cones and echoes in one pass) against the
    definition: each cone tested on every point of the map as it is then, each
    echo's points put in after the cones before it."""
    from mmdrake.perception.voxel_map import Cone, VoxelMap
    rng = np.random.default_rng(12)
    for _ in range(300):
        m = VoxelMap().added(rng.uniform(-3.0, 3.0, (int(rng.integers(0, 300)), 3)))
        edits = [_random_cone(rng) if rng.random() < 0.6 else
                 (rng.uniform(-2.0, 2.0, (int(rng.integers(0, 40)), 3)),
                  (int(rng.integers(5)),)) for _ in range(int(rng.integers(1, 12)))]
        one_at_a_time = m
        for e in edits:
            if isinstance(e, Cone):
                keep = ~_inside_everywhere(one_at_a_time, *e)
                one_at_a_time = VoxelMap(one_at_a_time.keys[keep],
                                         one_at_a_time.points[keep], one_at_a_time.seen)
            else:
                one_at_a_time = one_at_a_time.added(*e)
        at_once = m.edited(edits)
        assert np.array_equal(at_once.points, one_at_a_time.points)
        assert at_once.seen == one_at_a_time.seen
    assert m.edited([]) is m
