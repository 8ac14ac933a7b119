"""Sensed mode's heading cameras, the cameras' free-space clearing and the damper's
margin from the map (issue 21): what sees a sphere floating at the arm's height."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from mmdrake.core.avoid_static_obstacle import Proximity
from mmdrake.core.robot import BASE_RADIUS, RATES
from mmdrake.extensions.velocity_damper import OBSTACLE_MARGIN
from mmdrake.perception import heading_camera
from mmdrake.perception.obstacle_map import DAMPER_MARGIN
from mmdrake.perception.voxel_map import VoxelMap
from mmdrake.perception.wrist_camera import DEPTH_FAR, DepthProjection
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data

AHEAD = [2.0, 1.0, 1.1]  # m: a sphere at the arm's height, ahead of the wheels at 0


def _scenario(obstacles, source="sensors", steer=0.0):
    data = dict(name="floating", method="default", duration=4.0, seed=0,
                start=dict(base_x=1.0, base_y=1.0, steer=steer),
                goal=[3.6, 1.2, 0.6], room=dict(size=[5.0, 3.0]),
                obstacles=[dict(name=f"ball_{i}", position=p,
                                shape={"__tag__": "Sphere", "radius": 0.15})
                           for i, p in enumerate(obstacles)],
                perception=dict(source=source))
    return scenario_from_data(data, source="test")


def _image(built, context, name):
    camera = built.systems[f"{name}_camera"]
    c = camera.GetMyContextFromRoot(context)
    return (camera.depth_image_32F_output_port().Eval(c),
            camera.body_pose_in_world_output_port().Eval(c))


def test_the_heading_cameras_see_floating_spheres_ahead_and_astern_the_sonar_misses():
    for steer in (0.0, math.pi / 2):
        heading = np.array([math.cos(steer), math.sin(steer)])
        ahead, astern = ([*(np.array([1.0, 1.0]) + side * heading), 1.1]
                         for side in (1, -1))
        built = build_diagram(_scenario([ahead, astern], steer=steer))
        context = built.diagram.CreateDefaultContext()
        projection = DepthProjection(heading_camera.camera_info())
        for name, centre in zip(heading_camera.NAMES, (ahead, astern), strict=True):
            depth, X_WC = _image(built, context, name)
            # Each camera looks along the wheels (one back), up by PITCH.
            view = X_WC.rotation().matrix()[:, 2]
            assert math.asin(view[2]) == pytest.approx(heading_camera.PITCH, abs=1e-9)
            toward = np.array(centre[:2]) - [1.0, 1.0]
            assert view[:2] @ toward / np.linalg.norm(view[:2]) > 0.99
            points = projection.points(depth.data, X_WC)
            assert len(points) > 50
            r = np.linalg.norm(points - centre, axis=1)
            assert np.all(np.abs(r - 0.15) < 0.025)  # on that sphere (VTK's facets)
        # The rings at the base's height pass under both.
        ring = built.systems["sonar_ring"]
        inspector = built.scene_graph.model_inspector()
        poses = [inspector.GetPoseInFrame(g) for g in built.obstacle_names]
        scan = ring.scan((1.0, 1.0), [(X.rotation().matrix(), X.translation())
                                       for X in poses])
        assert np.all(np.isinf(scan[:len(scan) // 4]))


def test_a_depth_image_clears_the_points_it_sees_past_and_keeps_the_rest():
    projection = DepthProjection()
    depth = np.full((48, 64, 1), 2.0, dtype=np.float32)
    depth[:, :8] = np.inf  # the left edge returned nothing
    depth[20:28, 40:48] = 1.0  # a near patch
    X_WC = RigidTransform()  # the camera at the origin, looking along +z
    points = np.array([
        [0.0, 0.0, 1.0],  # before the far wall: empty
        [0.0, 0.0, 1.95],  # on the wall (within the tolerance): kept
        [0.0, 0.0, 2.5],  # behind the wall: not seen, kept
        [0.0, 0.0, -1.0],  # behind the camera: kept
        [5.0, 0.0, 1.0],  # outside the view: kept
    ])
    assert projection.free(points, depth, X_WC, 0.08).tolist() == [
        True, False, False, False, False]
    # A pixel with no return clears its ray up to the camera's range.
    fx, fy, cx, cy = DepthProjection()._intrinsics[:4]
    left = [(2 - cx) / fx, 0.0, 1.0]
    ray = np.array([np.multiply(left, z) for z in (1.0, 2.8, DEPTH_FAR + 0.5)])
    assert projection.free(ray, depth, X_WC, 0.08).tolist() == [True, True, False]
    # Beside the near patch, its nearer depth holds (the neighbours' minimum).
    beside = np.array([[(39 - cx) / fx * 1.5, (24 - cy) / fy * 1.5, 1.5]])
    assert not projection.free(beside, depth, X_WC, 0.08)[0]


def test_the_map_loses_a_spurious_point_in_view_and_keeps_one_in_a_spheres_shadow():
    built = build_diagram(_scenario([AHEAD]))
    camera_at = np.array([1.0 + heading_camera.MOUNT[0], 1.0, heading_camera.MOUNT[1]])
    centre = np.array(AHEAD)
    u = (centre - camera_at) / np.linalg.norm(centre - camera_at)
    spurious = camera_at + 0.4 * u  # between the camera and the sphere
    shadow = centre + 0.4 * u  # behind the sphere, seen from the camera
    sim = Simulator(built.diagram)
    obstacle_map = built.systems["obstacle_map"]
    c = obstacle_map.GetMyMutableContextFromRoot(sim.get_mutable_context())
    c.get_mutable_abstract_state(0).set_value(VoxelMap().added([spurious, shadow]))
    sim.AdvanceTo(0.15)  # one update with the cameras' images
    m = c.get_abstract_state(0).get_value()
    assert len(m.near(spurious, 0.01)) == 0
    assert len(m.near(shadow, 0.01)) == 1
    assert len(m.near(centre, 0.16)) > 10  # the sphere's surface, from the camera


def test_the_damper_keeps_the_sensed_margin_from_the_map_and_the_truths_from_truth():
    assert DAMPER_MARGIN > OBSTACLE_MARGIN
    d = (DAMPER_MARGIN + OBSTACLE_MARGIN) / 2
    for source, stops in (("sensors", True), ("truth", False)):
        built = build_diagram(_scenario([[3.0, 2.5, 1.1]], source=source))
        damper = built.systems["velocity_damper"]
        base = next(g for g, info in built.robot_geometries.items()
                    if info.name == "limb_base")
        prox = Proximity()
        prox.distance.append(d)
        prox.robot_id.append(base)
        prox.part.append("limb_base")
        prox.obstacle_id.append(next(iter(built.obstacle_names)))
        prox.obstacle.append("ahead")
        prox.p_GC.append(np.array([BASE_RADIUS, 0.0, 0.0]))
        prox.n_away.append(np.array([-1.0, 0.0, 0.0]))  # the obstacle at +x
        rates = np.zeros(len(RATES))
        rates[1] = 0.5  # driving along +x (the wheels at 0)
        q = np.zeros(built.robot.nq)
        k = damper.scale(q, rates, prox)
        assert (k == 0.0) == stops, source
