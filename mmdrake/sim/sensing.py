"""Sensed mode's systems in the diagram (`perception: {source: sensors}`, issue 21).

The sonar ring, the wrist camera and the heading cameras feed the obstacle map
(mmdrake.perception); the avoid schema reads its pairs from the map
(`sensed_proximity`) and every system reading the avoid schema's `proximity`
(circulation, sliding, the velocity damper) sees the map's pairs. A second avoid
system, not a schema, keeps the ground-truth pairs for the run monitor, which
judges the run on the truth.
"""

from __future__ import annotations

import dataclasses

from pydrake.geometry import Role

from mmdrake.core.avoid_static_obstacle import AvoidStaticObstacles, RepulsionProfile
from mmdrake.core.robot import BASE_RADIUS
from mmdrake.perception import heading_camera
from mmdrake.perception import look_around as start_look
from mmdrake.perception.heading_camera import add_heading_cameras
from mmdrake.perception.map_navigator import MapNavigator
from mmdrake.perception.obstacle_map import REGION_NAMES, ObstacleMap, sonar_schedule
from mmdrake.perception.sonar import SonarRing
from mmdrake.perception.wrist_camera import DepthProjection, add_wrist_camera, warm_up
from mmdrake.pilot.navigator import route_navigator
from mmdrake.pilot.state import PilotEvent
from mmdrake.sim import config as sc

TRUTH = "truth_proximity"  # the system giving the monitor its ground-truth pairs


def add_sensing(w, profile: RepulsionProfile):
    """Adds the sensors, the map and the ground-truth pairs to Wiring `w`;
    returns the map's names of sensed regions, the avoid schema's `obstacle_names`."""
    s, world = w.s, w.world
    inspector = world.scene_graph.model_inspector()
    obstacle_ids = list(world.obstacle_names)
    moving = set(world.moving.geometry_ids) if world.moving is not None else set()
    every, echoes_step = sonar_schedule(s.control_period)  # the map's read of the ring
    truth = w.add(AvoidStaticObstacles(
        w.robot, world.robot_geometries, world.obstacle_names, profile=profile),
        TRUTH, query=w.query, position=w.position)
    ring = w.add(SonarRing(
        w.robot, [(gid, inspector.GetShape(gid)) for gid in obstacle_ids],
        period=s.control_period, seed=s.seed, moving=moving,
        report_every=every, report_step=echoes_step - 1), "sonar_ring",
        position=w.position, query=w.query)
    keep = {gid if gid in moving else inspector.GetGeometryIdByName(
        inspector.GetFrameId(gid), Role.kPerception, f"{name}_visual")
        for gid, name in world.obstacle_names.items()}  # what the cameras see
    camera = add_wrist_camera(w.builder, world.scene_graph, world.plant, w.robot, keep)
    w.systems["wrist_camera"] = camera
    heading = add_heading_cameras(w.builder, world.scene_graph, world.plant, w.robot, keep)
    w.systems.update({sensor.get_name(): sensor for sensor in heading.values()})
    # The robot scans once before it moves: the obstacles where they start.
    poses = [inspector.GetPoseInFrame(gid) for gid in obstacle_ids]
    scan = ring.scan((s.start.base_x, s.start.base_y),
                     [(X.rotation().matrix(), X.translation()) for X in poses])
    w.add(ObstacleMap(
        w.robot, world.robot_geometries, inspector, obstacle_ids,
        influence=profile.influence, period=s.control_period, start_scan=scan),
        "obstacle_map",
        sonar=ring.GetOutputPort("readings"), query=w.query,
        truth_proximity=truth.GetOutputPort("proximity"),
        camera_depth=camera.depth_image_32F_output_port(),
        camera_pose=camera.body_pose_in_world_output_port(),
        **{f"{name}_{port}": getattr(sensor, method)()
           for name, sensor in heading.items()
           for port, method in (("depth", "depth_image_32F_output_port"),
                                ("pose", "body_pose_in_world_output_port"))})
    return dict(REGION_NAMES)


def connect_sensed(w):
    """The avoid schema's pairs from the map."""
    w.builder.Connect(w.out("obstacle_map", "proximity"),
                      w.systems["avoid_static_obstacle"].GetInputPort("sensed_proximity"))


def monitor_proximity(w):
    """The pairs the run monitor reads: the ground truth's."""
    name = TRUTH if TRUTH in w.systems else "avoid_static_obstacle"
    return w.out(name, "proximity")


def navigator(w, known, room: float, waist: float):
    """The pilot's navigator factory: on the scenario's obstacles, or in sensed
    mode on the map (`map_navigator`)."""
    s = w.s
    if not w.sensed:
        return lambda: route_navigator(known, room, s.goal, waist)
    obstacle_map = w.systems["obstacle_map"]
    return lambda: MapNavigator(lambda: (obstacle_map.latest, obstacle_map.updates),
                                room, s.goal, waist)


def known_before_start(w):
    """The obstacles the pilot plans on before the start, and its configuration:
    in sensed mode none, and no timed motion (the base follows the schemas, which
    read the map); otherwise the scenario's."""
    if not w.sensed:
        return sc.static_obstacles(w.s), w.s.pilot  # a moving one blocks no plan
    w.pilot_events.append(PilotEvent(
        0.0, "sensed", "the obstacles are only sensed: no timed motion planned, the "
        "base follows the schemas, which read the obstacle map"))
    return [], dataclasses.replace(w.s.pilot, plan_first=False)


def perception_report(built, report: dict) -> dict:
    """The sensed run's part of the report: the map's size, the obstacles some
    sensor returned and those none did, and `failure_cause` `unsensed_obstacle`
    when the run failed (not reached, or a contact) at an obstacle never sensed."""
    m = built.systems["obstacle_map"].latest
    names = [ob.name for ob in built.scenario.obstacles]
    unsensed = [n for i, n in enumerate(names) if i not in m.seen]
    closest = (report.get("min_clearance_between") or [None, None])[1]
    failed = report["status"] != "reached" or (report["min_clearance"] or 1.0) < 0
    cause = "unsensed_obstacle" if failed and closest in unsensed else None
    return {"source": "sensors", "map_points": len(m),
            "sensed_obstacles": [n for n in names if n not in unsensed],
            "unsensed_obstacles": unsensed, "failure_cause": cause}


def warm_up_cameras(built, root_context):
    """In sensed mode, the cameras' renderer's first images made in the
    simulator's context `root_context` before the start (`wrist_camera.warm_up`):
    its image, or None without sensors."""
    if "obstacle_map" not in built.systems:
        return None
    sg = built.scene_graph
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(root_context))
    return warm_up(query, built.scenario.room.size)


def look_around(built, root_context):
    """In sensed mode, the heading cameras' images as the wheels turn a half
    turn before the start (`look_around`), within the avoid schema's influence
    of the base's side, put in the map's state in the simulator's context
    `root_context`: the start's map. Returns the map, or None without sensors."""
    obstacle_map = built.systems.get("obstacle_map")
    if obstacle_map is None:
        return None
    sg = built.scene_graph
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(root_context))
    context = obstacle_map.GetMyMutableContextFromRoot(root_context)
    m = obstacle_map.map_in(context)
    projection = DepthProjection(heading_camera.camera_info())
    s = built.scenario
    reach = BASE_RADIUS + s.controller.avoid_obstacles.influence
    for name in heading_camera.NAMES:
        shots = start_look.images(built.systems[f"{name}_camera"], root_context, query)
        m = start_look.take_in(m, shots, projection, query, list(built.obstacle_names),
                               (s.start.base_x, s.start.base_y), reach)
    obstacle_map.start_with(context, m)
    return m
