"""The world of a scenario: the robot's plant, its obstacles and the room.

The plant is a kinematic model only: it owns the geometry, SceneGraph places it
(paper 5: the desired joint speeds are used directly). Geometry ids are resolved
once; of the robot's own pairs only robot.SELF_PAIRS are queried.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant

from mmdrake.core.robot import SELF_PAIRS, RobotModel, add_robot
from mmdrake.sim import config as sc
from mmdrake.sim.obstacle_motion import MovingObstacles, add_moving_obstacles, drake_shape


@dataclasses.dataclass
class World:
    """The plant (finalized), its scene graph and the name-resolved geometry."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: RobotModel
    robot_geometries: dict
    obstacle_names: dict
    moving: MovingObstacles | None = None  # the moving obstacles' source, if any


def add_world(builder, s: sc.Scenario) -> World:
    """Adds SceneGraph and the robot's plant with the static obstacles and the
    floor, and the moving obstacles' own source (`obstacle_motion`)."""
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.set_name("scene_graph")
    plant = MultibodyPlant(0.0)
    plant.set_name("plant")
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = add_robot(plant)
    static = sc.static_obstacles(s)
    obstacle_ids = add_obstacles(plant, static)
    add_room(plant, s.room)
    plant.Finalize()
    robot = RobotModel(plant, instance)
    robot_geometries = robot.collision_geometries(scene_graph.model_inspector())
    obstacle_names = {gid: ob.name for gid, ob in zip(obstacle_ids, static, strict=True)}
    scene_graph.collision_filter_manager().Apply(self_pair_filter(robot_geometries))
    moving = add_moving_obstacles(builder, scene_graph, sc.moving_obstacles(s))
    if moving is not None:
        movers = sc.moving_obstacles(s)
        obstacle_names.update(zip(moving.geometry_ids, (ob.name for ob in movers),
                                  strict=True))
        # Only robot-obstacle pairs are queried: none between obstacles.
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(list(obstacle_names))))
    return World(plant, scene_graph, robot, robot_geometries, obstacle_names, moving)


def add_obstacles(plant: MultibodyPlant, obstacles: Sequence[sc.Obstacle]) -> list:
    """Registers each obstacle on the world body (proximity and illustration)."""
    ids = []
    for ob in obstacles:
        X_WG = RigidTransform(np.asarray(ob.position, dtype=float))
        shape = drake_shape(ob.shape)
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


def check_start_free(built, source: str):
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


