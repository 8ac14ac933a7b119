"""Sensed mode (issue 21): the sonar ring, the wrist camera, the obstacle map, and
the run on them."""

import math

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.math import RotationMatrix

from mmdrake.perception import sonar
from mmdrake.perception.point_distance import shape_params, signed_distances
from mmdrake.perception.raycast import Primitive
from mmdrake.perception.voxel_map import VOXEL, VoxelMap, cap
from mmdrake.perception.wrist_camera import DepthProjection
from mmdrake.sim import config as sc
from mmdrake.sim import sensing
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data
from mmdrake.sim.session import run_scenario


def _wall(distance, angle, half=(0.05, 3.0, 1.0)):
    """A thin box whose face normal makes `angle` with +x, its face `distance`
    from the sensor at bearing 0 of a base at the origin."""
    R = RotationMatrix.MakeZRotation(angle).matrix()
    n = R[:, 0]
    apex = sonar.origin((0.0, 0.0), 0.0)
    centre = apex + (distance + half[0]) * n
    return [(Primitive("box", half, float(np.linalg.norm(half))), R, centre)]


def test_a_sonar_facing_a_box_reads_its_range_within_the_noise():
    shapes = _wall(1.6, 0.0)
    rng = np.random.default_rng(7)
    readings = [sonar.reading(shapes, (0.0, 0.0), 0.0, float(rng.standard_normal()))[0]
                for _ in range(50)]
    sigma = sonar.NOISE_SIGMA + sonar.NOISE_PER_M * 1.6
    assert abs(np.mean(readings) - 1.6) < sigma
    assert max(abs(r - 1.6) for r in readings) < 4 * sigma
    assert sonar.reading(shapes, (0.0, 0.0), 0.0, 0.0) == (pytest.approx(1.6), 0)
    # The sensor turned away sees nothing.
    assert sonar.reading(shapes, (0.0, 0.0), math.pi, 0.0)[0] == math.inf


def test_a_grazing_wall_gives_no_echo():
    half = sonar.BEAM_WIDTH / 2
    critical = sonar.CRITICAL_INCIDENCE
    for angle in (0.0, critical - half - 0.05):
        assert math.isfinite(sonar.reading(_wall(1.5, angle), (0, 0), 0.0, 0.0)[0]), angle
    for angle in (critical + half + 0.05, math.radians(80)):
        assert sonar.reading(_wall(1.5, angle), (0, 0), 0.0, 0.0)[0] == math.inf, angle


def test_the_ring_fires_every_sensor_once_a_ring_opposite_ones_together():
    per_ring = sonar.SENSORS // sonar.FIRED_TOGETHER
    fired = [sonar.firing(k) for k in range(per_ring)]
    assert sorted(i for f in fired for i in f) == list(range(sonar.RINGS * sonar.SENSORS))
    b = sonar.sensor_bearings()
    for f in fired:
        for ring in range(sonar.RINGS):
            i, j = f[ring * sonar.FIRED_TOGETHER:(ring + 1) * sonar.FIRED_TOGETHER]
            assert abs(b[j] - b[i]) == pytest.approx(math.pi)
    assert sonar.firing(per_ring) == sonar.firing(0)
    since = [i for k in range(10) for i in sonar.firing(k)]
    assert sonar.fired_since(0.1, 0.01, 10) == since


def _one_box_scenario(seed=0, source="sensors", **extra):
    data = dict(name="sensed_box", method="default", duration=8.0, seed=seed,
                start=dict(base_x=1.0, base_y=1.0),
                goal=[3.6, 1.2, 0.6], room=dict(size=[5.0, 3.0]),
                obstacles=[dict(name="crate", position=[2.2, 1.9, 0.4],
                                shape={"__tag__": "Box", "size": [0.4, 0.6, 0.8]})],
                perception=dict(source=source))
    data.update(extra)
    return scenario_from_data(data, source="test")


def _sonar_state(seed, t=0.3):
    built = build_diagram(_one_box_scenario(seed))
    from pydrake.systems.analysis import Simulator
    sim = Simulator(built.diagram)
    sim.AdvanceTo(t)
    ring = built.systems["sonar_ring"]
    return ring.GetOutputPort("readings").Eval(ring.GetMyContextFromRoot(
        sim.get_context())).copy()


def test_the_ring_timing_and_its_readings_are_deterministic():
    a, b, c = _sonar_state(0), _sonar_state(0), _sonar_state(1)
    assert np.array_equal(a, b)
    n, total = sonar.SENSORS, sonar.RINGS * sonar.SENSORS  # the upper ring; both
    echoed = np.isfinite(a[:n])
    assert echoed.any() and not echoed.all()
    assert not np.array_equal(a[:n][echoed], c[:n][echoed])  # the noise follows the seed
    # The crate, up and to the right of the start, echoes to the sensors facing it.
    assert {int(i) for i in a[total:total + n][echoed]} == {0}
    bearings = sonar.bearings()[echoed]
    assert np.all((bearings > 0.1) & (bearings < math.pi / 2 + 0.3))


def test_the_maps_distance_query_against_a_known_point_set():
    rng = np.random.default_rng(3)
    cells = rng.integers(-30, 30, size=(200, 3))
    points = (cells + 0.5) * VOXEL
    m = VoxelMap().added(points)
    unique = np.unique(points, axis=0)
    assert len(m) == len(unique)
    for p in rng.uniform(-2, 2, size=(20, 3)):
        assert m.distance(p) == pytest.approx(np.linalg.norm(unique - p, axis=1).min())
    assert len(m.near(points[0], 0.0)) == 1
    assert m.added(points) is m  # nothing new
    # Carving a cone takes out what it holds and nothing else.
    near = VoxelMap().added((rng.integers(-12, 12, size=(400, 3)) + 0.5) * VOXEL)
    carved = near.carved(np.zeros(3), 0.0, math.radians(20), 0.9)
    gone = {tuple(p) for p in near.points} - {tuple(p) for p in carved.points}
    half = math.radians(20)
    expected = {tuple(p) for p in near.points
                if abs(math.atan2(p[1], p[0])) <= half
                and abs(math.atan2(p[2], math.hypot(p[0], p[1]))) <= half
                and np.linalg.norm(p) < 0.9 - VOXEL}
    assert gone == expected and len(gone) >= 3


def test_a_cap_lies_at_its_range_across_its_sector():
    apex = np.array([1.0, 2.0, 0.3])
    p = cap(apex, 0.5, math.radians(7.5), math.radians(13), 1.2, (0.0, 1.0))
    assert np.allclose(np.linalg.norm(p - apex, axis=1), 1.2)
    az = np.arctan2(p[:, 1] - apex[1], p[:, 0] - apex[0])
    assert np.all(np.abs(az - 0.5) <= math.radians(7.5) + 1e-9)


def test_the_point_distances_match_scene_graphs():
    built = build_diagram(_one_box_scenario())
    context = built.diagram.CreateDefaultContext()
    query = built.scene_graph.get_query_output_port().Eval(
        built.scene_graph.GetMyContextFromRoot(context))
    inspector = built.scene_graph.model_inspector()
    rng = np.random.default_rng(0)
    points = np.array([1.0, 1.0, 0.6]) + rng.uniform(-0.9, 0.9, size=(300, 3))
    checked = 0
    for gid in built.robot_geometries:
        kind, dims = shape_params(inspector.GetShape(gid))
        X = query.GetPoseInWorld(gid)
        R = X.rotation().matrix()
        d, witness, grad = signed_distances(kind, dims, (points - X.translation()) @ R)
        for k, p in enumerate(points):
            for ref in query.ComputeSignedDistanceToPoint(p, 0.3):
                if ref.id_G == gid:
                    checked += 1
                    assert d[k] == pytest.approx(ref.distance, abs=1e-9)
                    if d[k] > 1e-3:
                        assert np.allclose(witness[k], ref.p_GN, atol=1e-9)
                        assert np.allclose(R @ grad[k], ref.grad_W, atol=1e-9)
    assert checked > 50


def test_the_cameras_points_land_on_the_obstacles_surface():
    """The arm straight up, the camera looks up at a slab above the robot."""
    s = _one_box_scenario(obstacles=[dict(
        name="slab", shape={"__tag__": "Box", "size": [2.0, 2.0, 0.2]},
        position=[1.0, 1.0, 2.1])])
    built = build_diagram(s)
    context = built.diagram.CreateDefaultContext()
    camera = built.systems["wrist_camera"]
    cam_context = camera.GetMyContextFromRoot(context)
    depth = camera.depth_image_32F_output_port().Eval(cam_context)
    X_WC = camera.body_pose_in_world_output_port().Eval(cam_context)
    points = DepthProjection().points(depth.data, X_WC)
    assert len(points) > 1000
    query = built.scene_graph.get_query_output_port().Eval(
        built.scene_graph.GetMyContextFromRoot(context))
    slab = next(iter(built.obstacle_names))
    for p in points[::37]:
        d = [r.distance for r in query.ComputeSignedDistanceToPoint(p, 0.05)
             if r.id_G == slab]
        assert d and abs(d[0]) < 0.005
    # The robot and the floor are not in the camera's picture.
    inspector = built.scene_graph.model_inspector()
    seen = inspector.GetAllGeometryIds(Role.kPerception)
    assert all(inspector.GetFrameId(g) == inspector.world_frame_id() for g in seen)


def test_a_sensed_scene_is_reached_with_no_contact_and_the_crate_sensed():
    result = run_scenario(_one_box_scenario())
    r = result.report
    assert r["status"] == "reached", r["failure"]
    assert r["min_clearance"] > 0.0
    assert r["perception"]["sensed_obstacles"] == ["crate"]
    assert r["perception"]["failure_cause"] is None
    assert "pilot" in result.built.systems and "obstacle_map" in result.built.systems


def test_truth_mode_has_no_sensors_and_a_bad_source_is_one_line():
    built = build_diagram(_one_box_scenario(source="truth"))
    assert not {"sonar_ring", "obstacle_map", "wrist_camera", "heading_camera",
                "astern_camera", sensing.TRUTH} & set(
        built.systems)
    with pytest.raises(sc.ScenarioError, match="perception.source"):
        _one_box_scenario(source="radar")


class _Built:
    def __init__(self, scenario, seen):
        self.scenario = scenario
        m = VoxelMap(seen=frozenset(seen))
        self.systems = {"obstacle_map": type("M", (), {"latest": m})()}


def test_a_failure_at_an_obstacle_never_sensed_is_classified_so():
    s = _one_box_scenario(obstacles=[
        dict(name="seen", position=[2.0, 2.0, 0.5]),
        dict(name="hidden", position=[3.0, 2.0, 0.5])])
    report = dict(status="stuck", min_clearance=0.05,
                  min_clearance_between=["limb_base", "hidden"])
    p = sensing.perception_report(_Built(s, {0}), report)
    assert p["unsensed_obstacles"] == ["hidden"] and p["sensed_obstacles"] == ["seen"]
    assert p["failure_cause"] == "unsensed_obstacle"
    report.update(min_clearance_between=["limb_base", "seen"])
    assert sensing.perception_report(_Built(s, {0}), report)["failure_cause"] is None
    report.update(status="reached", min_clearance=-0.01,
                  min_clearance_between=["limb_base", "hidden"])
    assert sensing.perception_report(_Built(s, {0}), report)["failure_cause"] \
        == "unsensed_obstacle"
    report.update(min_clearance=0.1)
    assert sensing.perception_report(_Built(s, {0}), report)["failure_cause"] is None



def test_the_pilots_navigator_plans_on_the_map_and_again_as_it_grows():
    """Reads never plan: the next plan is made by the checks' budgets, the last
    one in use meanwhile."""
    from mmdrake.perception.map_navigator import REPLAN_UPDATES, MapNavigator
    state = {"map": VoxelMap(), "updates": 0}
    nav = MapNavigator(lambda: (state["map"], state["updates"]), 5.0, [4.0, 2.5, 0.6],
                       math.pi)
    assert not nav.ready and nav.advance(100000) and nav.plans == 1
    free = nav.cost_at(1.0, 2.5)
    # A wall across the room's middle, with a gap at its top end.
    wall = np.array([[2.5, y, 0.3] for y in np.arange(0.0, 4.0, 0.04)])
    state.update(map=state["map"].added(wall), updates=REPLAN_UPDATES - 1)
    nav.refresh(100000)
    assert nav.cost_at(1.0, 2.5) == free and nav.plans == 1  # not yet
    state["updates"] = REPLAN_UPDATES
    assert nav.cost_at(1.0, 2.5) == free and nav.plans == 1  # a read does not plan
    budgets = 0
    while nav.plans == 1:
        nav.refresh(1000)
        budgets += 1
        assert budgets < 100
    around = nav.cost_at(1.0, 2.5)
    assert budgets > 2 and nav.plans == 2 and around > free + 1.0
    waypoint = nav.waypoint(1.0, 2.5)
    assert waypoint[1] > 2.5  # toward the gap


def test_a_sensed_run_is_the_same_run_again():
    a, b = (run_scenario(_one_box_scenario(duration=2.0)) for _ in range(2))
    assert np.array_equal(a.trajectory["q"], b.trajectory["q"])
    ma, mb = (r.built.systems["obstacle_map"].latest for r in (a, b))
    assert len(ma) > 0 and np.array_equal(ma.points, mb.points)


def test_the_recording_draws_the_sensed_map_under_its_own_path():
    result = run_scenario(_one_box_scenario(duration=1.0), record=True)
    meshcat = result.built.meshcat
    assert meshcat.HasPath("/sensed/points_000") and meshcat.HasPath("/sensed/points_001")
    truth = run_scenario(_one_box_scenario(duration=0.2, source="truth"), record=True)
    assert not truth.built.meshcat.HasPath("/sensed")


def test_the_maps_echoes_and_images_are_taken_in_at_different_steps(monkeypatch):
    """The map's update is split over two control steps half a map period apart,
    neither a pilot check's:
    the rings' echoes at one, the cameras' images at the other (no step does
    both; each comes every map period)."""
    from mmdrake.perception import obstacle_map
    from mmdrake.sim.session import simulate

    times = {"sonar": [], "camera": []}
    add_sonar, add_camera = (obstacle_map.ObstacleMap._update,
                             obstacle_map.ObstacleMap._add_camera)

    def sonar_at(self, context, state):
        times["sonar"].append(round(context.get_time(), 6))
        return add_sonar(self, context, state)

    def camera_at(self, context, m, *args):
        times["camera"].append(round(context.get_time(), 6))
        return add_camera(self, context, m, *args)

    monkeypatch.setattr(obstacle_map.ObstacleMap, "_update", sonar_at)
    monkeypatch.setattr(obstacle_map.ObstacleMap, "_add_camera", camera_at)
    simulate(build_diagram(_one_box_scenario(duration=1.0)))
    period = obstacle_map.MAP_PERIOD
    cameras = sorted(set(times["camera"]))
    assert len(times["sonar"]) >= 8 and len(cameras) >= 8
    assert not set(times["sonar"]) & set(cameras)
    # Neither at the pilot's checks (whole map periods); the images half a period
    # after the echoes.
    for t in times["sonar"] + cameras:
        assert 0.005 < t % period < period - 0.005
    for t in cameras:
        assert any(math.isclose(t - e, period / 2, abs_tol=1e-6) for e in times["sonar"])
