"""The diagram builder: one function that wires figure 1 of the paper in Drake.

    integrator (q) ─┬─> MultibodyPositionToGeometryPose ─> SceneGraph ─> Meshcat
                    ├─> move-to-goal ──────wrenches_0──┐
                    │        └─goal_distance─> damping ─┤
                    ├─> avoid-static-obstacle ─wrenches_1─> MoveRobot ─rates─> integrator
                    └─> (user schemas) ────wrenches_k──┘
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
    SceneGraph,
)
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from mmdrake.core.damping import ArtificialDamping, PiecewiseLinear
from mmdrake.core.integrator import SynchroDriveIntegrator
from mmdrake.core.move_robot import MoveRobot
from mmdrake.core.robot import RATES, SELF_PAIRS, RobotModel, add_robot
from mmdrake.core.schemas import (
    AvoidJointLimits,
    AvoidPast,
    AvoidStaticObstacles,
    MoveToGoal,
    MoveToWaypoint,
    Noise,
    RepulsionProfile,
)
from mmdrake.pilot.motion_plan import plan_base_motion
from mmdrake.pilot.navigator import BaseMap, Navigator
from mmdrake.pilot.supervisor import Pilot, PilotEvent, select_damping, timed_slack
from mmdrake.sim import config as sc
from mmdrake.sim.monitor import RunMonitor


@dataclasses.dataclass
class BuildContext:
    """What a schema factory gets to build a schema for this diagram."""

    scenario: sc.Scenario
    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel
    robot_geometries: dict
    obstacle_names: dict


SchemaFactory = Callable[[BuildContext], LeafSystem]


@dataclasses.dataclass
class MobileManipulatorDiagram:
    """The built diagram and handles to its parts."""

    diagram: Diagram
    scenario: sc.Scenario
    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel
    integrator: SynchroDriveIntegrator
    move_to_goal: MoveToGoal
    avoid: AvoidStaticObstacles
    schemas: list
    damping: ArtificialDamping
    move_robot: MoveRobot
    monitor: RunMonitor
    controller: sc.ControllerConfig
    pilot: Pilot | None
    robot_geometries: dict
    obstacle_names: dict
    meshcat: Meshcat | None = None
    visualizer: MeshcatVisualizer | None = None

    def start_positions(self) -> np.ndarray:
        return self.robot.positions_from_dict(dataclasses.asdict(self.scenario.start))


def _drake_shape(shape):
    if isinstance(shape, sc.Sphere):
        return DrakeSphere(shape.radius)
    if isinstance(shape, sc.Box):
        return DrakeBox(*shape.size)
    return DrakeCylinder(shape.radius, shape.length)


def add_obstacles(plant: MultibodyPlant, obstacles: Sequence[sc.Obstacle]) -> list:
    """Registers each obstacle on the world body (proximity and illustration)."""
    ids = []
    for ob in obstacles:
        X_WG = RigidTransform(np.asarray(ob.position, dtype=float))
        shape = _drake_shape(ob.shape)
        ids.append(plant.RegisterCollisionGeometry(
            plant.world_body(), X_WG, shape, ob.name, CoulombFriction()))
        plant.RegisterVisualGeometry(plant.world_body(), X_WG, shape,
                                     f"{ob.name}_visual", np.asarray(ob.color))
    return ids


def add_room(plant: MultibodyPlant, room: sc.Room):
    """The floor as a thin visual slab (not in the proximity role)."""
    sx, sy = room.size
    plant.RegisterVisualGeometry(
        plant.world_body(), RigidTransform([sx / 2, sy / 2, -0.005]),
        DrakeBox(sx, sy, 0.01), "floor", np.array([0.82, 0.80, 0.74, 1.0]))


def self_pair_filter(robot_geometries: dict) -> CollisionFilterDeclaration:
    """Excludes every robot-robot pair except robot.SELF_PAIRS (for self-clearance)."""
    by_name = {info.name: gid for gid, info in robot_geometries.items()}
    declaration = CollisionFilterDeclaration().ExcludeWithin(
        GeometrySet(list(robot_geometries)))
    for near, far in SELF_PAIRS:
        declaration.AllowBetween(GeometrySet([by_name[n] for n in near]),
                                 GeometrySet([by_name[n] for n in far]))
    return declaration


def damping_functions(config: sc.DampingConfig) -> dict[str, PiecewiseLinear]:
    return {name: PiecewiseLinear(getattr(config, name).distances,
                                  getattr(config, name).values) for name in RATES}


def _connect_by_name(builder, system, sources: dict):
    """Connects every input port of `system` whose name is a key of `sources`."""
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if port.get_name() not in sources:
            raise ValueError(f"schema {system.get_name()}: no source for input "
                             f"port '{port.get_name()}'; known: {sorted(sources)}")
        builder.Connect(sources[port.get_name()], port)


def build_diagram(scenario: sc.Scenario, *, meshcat: Meshcat | None = None,
                  extra_schemas: Sequence[SchemaFactory] = (),
                  source: str = "<scenario>") -> MobileManipulatorDiagram:
    """Builds the complete diagram of one scenario.

    `extra_schemas` are factories of user schemas: LeafSystems with an output port
    `wrenches` (PseudoWrenches) and inputs named `position` and/or `query`.
    Raises ScenarioError when the start pose is in collision.
    """
    s = scenario
    cfg = sc.effective_controller(s.controller)
    builder = DiagramBuilder()

    # The plant is a kinematic model only: it owns the geometry, SceneGraph places it.
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.set_name("scene_graph")
    plant = MultibodyPlant(0.0)
    plant.set_name("plant")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = add_robot(plant)

    # World obstacles (sphere, box, cylinder) and the floor.
    obstacle_ids = add_obstacles(plant, s.obstacles)
    add_room(plant, s.room)
    plant.Finalize()
    robot = RobotModel(plant, instance)

    # Geometry ids resolved once; of the robot's own pairs only SELF_PAIRS are kept.
    inspector = scene_graph.model_inspector()
    robot_geometries = robot.collision_geometries(inspector)
    obstacle_names = {gid: ob.name
                      for gid, ob in zip(obstacle_ids, s.obstacles, strict=True)}
    scene_graph.collision_filter_manager().Apply(self_pair_filter(robot_geometries))

    # The kinematic integrator holds the positions; SceneGraph poses follow them.
    q0 = robot.positions_from_dict(dataclasses.asdict(s.start))
    integrator = builder.AddSystem(SynchroDriveIntegrator(robot, s.control_period, q0))
    integrator.set_name("integrator")
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(plant))
    to_pose.set_name("position_to_pose")
    position = integrator.GetOutputPort("position")
    builder.Connect(position, to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    query = scene_graph.get_query_output_port()

    # Motor schemas: move-to-goal, avoid-static-obstacle, and any user schemas.
    move_to_goal = builder.AddSystem(MoveToGoal(
        robot, s.goal, gain=cfg.move_to_goal.gain,
        steer_gain=cfg.move_to_goal.steer_gain, tolerance=s.stop.goal_tolerance,
        standoff=cfg.move_to_goal.standoff,
        standoff_slack=cfg.move_to_goal.standoff_slack, unwind=cfg.move_to_goal.unwind))
    move_to_goal.set_name("move_to_goal")
    builder.Connect(position, move_to_goal.GetInputPort("position"))
    a = cfg.avoid_obstacles
    avoid = builder.AddSystem(AvoidStaticObstacles(
        robot, robot_geometries, obstacle_names,
        profile=RepulsionProfile(a.profile, gain=a.gain, influence=a.influence,
                                 margin=a.margin),
        steer_gain=a.steer_gain, joint_repulsion=a.joint_repulsion,
        limb_repulsion=a.limb_repulsion,
        self_profile=RepulsionProfile(
            "linear", gain=cfg.avoid_self.gain, influence=cfg.avoid_self.influence,
            margin=cfg.avoid_self.margin) if cfg.avoid_self.enabled else None,
        circulation=a.circulation, goal=s.goal, period=s.control_period,
        circulation_input=cfg.pilot.enabled, goal_relief=a.goal_relief,
        sense_from_route=cfg.pilot.enabled and a.circulation_sense == "route"))
    avoid.set_name("avoid_static_obstacle")
    builder.Connect(query, avoid.GetInputPort("query"))
    builder.Connect(position, avoid.GetInputPort("position"))
    if a.goal_relief > 0:
        builder.Connect(move_to_goal.GetOutputPort("goal_distance"),
                        avoid.GetInputPort("goal_distance"))
    schemas = [move_to_goal, avoid]

    # Beyond the paper: joint-limit avoidance; noise and avoid-past (paper 2.3),
    # always on with a gain, or held for the pilot to switch on.
    pilot_on = cfg.pilot.enabled
    limits = None
    if cfg.joint_limits.gain > 0:
        limits = builder.AddSystem(AvoidJointLimits(
            robot, gain=cfg.joint_limits.gain, margin=cfg.joint_limits.margin))
        limits.set_name("avoid_joint_limits")
        builder.Connect(position, limits.GetInputPort("position"))
        schemas.append(limits)
    noise = past = None
    if cfg.noise.gain > 0 or pilot_on:
        noise = builder.AddSystem(Noise(
            robot, gain=cfg.noise.gain, persistence=cfg.noise.persistence, seed=s.seed,
            steer_gain=cfg.move_to_goal.steer_gain))
        noise.set_name("noise")
        builder.Connect(position, noise.GetInputPort("position"))
        schemas.append(noise)
    if cfg.avoid_past.gain > 0 or pilot_on:
        past = builder.AddSystem(AvoidPast(
            robot, gain=cfg.avoid_past.gain, radius=cfg.avoid_past.radius,
            period=cfg.avoid_past.period, memory=cfg.avoid_past.memory,
            steer_gain=cfg.move_to_goal.steer_gain))
        past.set_name("avoid_past")
        builder.Connect(position, past.GetInputPort("position"))
        schemas.append(past)
    bc = BuildContext(s, plant, scene_graph, robot, robot_geometries, obstacle_names)
    for factory in extra_schemas:
        schema = builder.AddSystem(factory(bc))
        _connect_by_name(builder, schema, {"position": position, "query": query})
        schemas.append(schema)

    # The pilot (paper 6) picks the damping for the task, plans the base's motion
    # and switches the escapes.
    pilot = None
    functions = damping_functions(cfg.damping)
    if pilot_on:
        def navigator():
            waist = robot.q_upper[robot.q_index["waist"]] - cfg.joint_limits.margin
            return Navigator(BaseMap(s.obstacles, 0.0, max(s.room.size)), s.goal,
                             comfort=cfg.pilot.route_clearance, waist_limit=waist)

        def motion_plan():
            p = cfg.pilot
            waist = robot.q_upper[robot.q_index["waist"]] - cfg.joint_limits.margin
            return plan_base_motion(
                BaseMap(s.obstacles, 0.0, max(s.room.size), top=p.timed_height), s.goal,
                (s.start.base_x, s.start.base_y, s.start.steer), margin=p.timed_margin,
                slack=timed_slack(p, s.goal[2]), waist_limit=waist,
                turn_rate=p.timed_turn_rate)

        pilot = builder.AddSystem(Pilot(
            cfg.pilot, robot, s.goal, progress=s.stop.stuck_progress,
            navigator=navigator, motion_plan=motion_plan,
            waist_margin=cfg.joint_limits.margin))
        pilot.set_name("pilot")
        builder.Connect(move_to_goal.GetOutputPort("goal_distance"),
                        pilot.GetInputPort("goal_distance"))
        builder.Connect(position, pilot.GetInputPort("position"))
        waypoint = builder.AddSystem(MoveToWaypoint(
            robot, steer_gain=cfg.move_to_goal.steer_gain))
        waypoint.set_name("move_to_waypoint")
        builder.Connect(position, waypoint.GetInputPort("position"))
        builder.Connect(pilot.GetOutputPort("waypoint"),
                        waypoint.GetInputPort("waypoint"))
        schemas.append(waypoint)
        split = builder.AddSystem(Demultiplexer(6))
        split.set_name("escape_gains")
        builder.Connect(pilot.GetOutputPort("escape"), split.get_input_port())
        builder.Connect(split.get_output_port(0), noise.GetInputPort("extra_gain"))
        builder.Connect(split.get_output_port(1), past.GetInputPort("extra_gain"))
        builder.Connect(split.get_output_port(2), move_to_goal.GetInputPort("gain_scale"))
        builder.Connect(split.get_output_port(3), avoid.GetInputPort("circulation_scale"))
        builder.Connect(split.get_output_port(4), avoid.GetInputPort("repulsion_scale"))
        if limits is not None:
            builder.Connect(split.get_output_port(4), limits.GetInputPort("gain_scale"))
        builder.Connect(split.get_output_port(5), move_to_goal.GetInputPort("unwind_scale"))
        if avoid.HasInputPort("route_heading"):
            builder.Connect(pilot.GetOutputPort("route_heading"),
                            avoid.GetInputPort("route_heading"))
        if cfg.pilot.choose_damping:
            chosen, reason = select_damping(s)
            functions = chosen or functions
            pilot.initial_events.append(PilotEvent(0.0, "damping", reason))
            pilot.reset()

    # Artificial damping, a function of the end effector's distance to the goal.
    damping = builder.AddSystem(ArtificialDamping(functions))
    damping.set_name("artificial_damping")
    builder.Connect(move_to_goal.GetOutputPort("goal_distance"),
                    damping.GetInputPort("goal_distance"))

    # MoveRobot sums the schemas' pseudo-wrenches into commanded rates.
    move_robot = builder.AddSystem(MoveRobot(
        robot, len(schemas), speed_limits=cfg.speed_limits, steering=cfg.steering,
        force_steer_gain=cfg.force_steer_gain, damper_rate=cfg.velocity_damper,
        self_damper_margin=cfg.avoid_self.margin,
        slide_range=a.influence if cfg.slide else 0.0, robot_geometries=robot_geometries,
        steer_feedforward=cfg.steer_feedforward if cfg.steering == "force" else 0.0,
        period=s.control_period, base_command=pilot is not None))
    move_robot.set_name("move_robot")
    builder.Connect(position, move_robot.GetInputPort("position"))
    builder.Connect(damping.GetOutputPort("damping"), move_robot.GetInputPort("damping"))
    for i, schema in enumerate(schemas):
        builder.Connect(schema.GetOutputPort("wrenches"),
                        move_robot.GetInputPort(f"wrenches_{i}"))
    if cfg.velocity_damper > 0 or cfg.slide:
        builder.Connect(avoid.GetOutputPort("proximity"),
                        move_robot.GetInputPort("proximity"))
    if pilot is not None:
        builder.Connect(pilot.GetOutputPort("base_command"),
                        move_robot.GetInputPort("base_command"))
    builder.Connect(move_robot.GetOutputPort("rates"), integrator.GetInputPort("rates"))

    # The run monitor logs every control step and decides when the run ends.
    monitor = builder.AddSystem(RunMonitor(
        robot, robot_geometries, obstacle_names, s.control_period, s.stop,
        influence=a.influence, pilot=pilot_on))
    monitor.set_name("run_monitor")
    builder.Connect(position, monitor.GetInputPort("position"))
    builder.Connect(move_robot.GetOutputPort("rates"), monitor.GetInputPort("rates"))
    builder.Connect(move_robot.GetOutputPort("drive_speeds"),
                    monitor.GetInputPort("drive_speeds"))
    builder.Connect(move_to_goal.GetOutputPort("tip_position"),
                    monitor.GetInputPort("tip_position"))
    builder.Connect(move_to_goal.GetOutputPort("goal_distance"),
                    monitor.GetInputPort("goal_distance"))
    builder.Connect(avoid.GetOutputPort("proximity"), monitor.GetInputPort("proximity"))
    builder.Connect(query, monitor.GetInputPort("query"))
    if pilot is not None:
        builder.Connect(pilot.GetOutputPort("failed"), monitor.GetInputPort("pilot_failed"))

    # Meshcat, headless, when asked for.
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, prefix="scene"))

    diagram = builder.Build()
    diagram.set_name(f"mmdrake:{s.name}")
    built = MobileManipulatorDiagram(
        diagram=diagram, scenario=s, plant=plant, scene_graph=scene_graph, robot=robot,
        integrator=integrator, move_to_goal=move_to_goal, avoid=avoid, schemas=schemas,
        damping=damping, move_robot=move_robot, monitor=monitor, controller=cfg,
        pilot=pilot,
        robot_geometries=robot_geometries, obstacle_names=obstacle_names,
        meshcat=meshcat, visualizer=visualizer)
    check_start_free(built, source)
    return built


def check_start_free(built: MobileManipulatorDiagram, source: str):
    """Raises ScenarioError if any robot geometry touches an obstacle at the start."""
    if not built.obstacle_names:
        return
    context = built.diagram.CreateDefaultContext()
    sg_context = built.scene_graph.GetMyContextFromRoot(context)
    query = built.scene_graph.get_query_output_port().Eval(sg_context)
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(0.0):
        if pair.distance > 0:
            continue
        ids = (pair.id_A, pair.id_B)
        robot_id = next((g for g in ids if g in built.robot_geometries), None)
        obstacle_id = next((g for g in ids if g in built.obstacle_names), None)
        if robot_id is None or obstacle_id is None:
            continue
        part = built.robot_geometries[robot_id].name
        raise sc.ScenarioError(
            source, "start", f"the robot's {part} touches obstacle "
            f"'{built.obstacle_names[obstacle_id]}' (signed distance "
            f"{pair.distance:.3f} m)")


