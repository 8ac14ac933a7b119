"""Moving obstacles (issue 21): their poses in SceneGraph as functions of time.

The paper's first claim is a controller "that can function in dynamic
environments". A moving obstacle (`velocity` or `path` in the scenario) is not
registered on the plant's world body as the static ones are
(`mmdrake.sim.world.add_obstacles`) but on a frame of its own SceneGraph source,
`MovingObstacles`, whose `geometry_pose` output places each frame at the
context's time. So every signed-distance query (the schemas', the run monitor's)
and the Meshcat recording see it where it is.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    IllustrationProperties,
    MakePhongIllustrationProperties,
    PerceptionProperties,
    ProximityProperties,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from mmdrake.sim import config as sc


class ObstacleTrajectory:
    """The centre of one moving obstacle against time: constant velocity from
    `position` at t = 0, or piecewise linear through its path's points, held
    before the first time and after the last."""

    def __init__(self, obstacle: sc.Obstacle):
        p0 = np.asarray(obstacle.position, dtype=float)
        if obstacle.path is None:
            self._velocity = np.asarray(obstacle.velocity, dtype=float)
            self._times, self._points = None, None
            self._p0 = p0
            return
        self._times = [float(t) for t in obstacle.path.times]
        self._points = np.asarray(obstacle.path.positions, dtype=float)
        self._velocity = None

    def _segment(self, t: float) -> int:
        """i with times[i] <= t < times[i + 1], clamped to [0, n - 2]."""
        i = bisect.bisect_right(self._times, t) - 1
        return min(max(i, 0), len(self._times) - 2)

    def position(self, t: float) -> np.ndarray:
        if self._times is None:
            return self._p0 + t * self._velocity
        times = self._times
        if t <= times[0]:
            return self._points[0].copy()
        if t >= times[-1]:
            return self._points[-1].copy()
        i = self._segment(t)
        a = (t - times[i]) / (times[i + 1] - times[i])
        return (1.0 - a) * self._points[i] + a * self._points[i + 1]

    def velocity(self, t: float) -> np.ndarray:
        """The centre's velocity (m/s): on a path, the segment's from its start,
        zero before the first time and from the last."""
        if self._times is None:
            return self._velocity.copy()
        times = self._times
        if t < times[0] or t >= times[-1]:
            return np.zeros(3)
        i = self._segment(t)
        return (self._points[i + 1] - self._points[i]) / (times[i + 1] - times[i])


def drake_shape(shape):
    """The Drake shape of a scenario shape."""
    if isinstance(shape, sc.Sphere):
        return Sphere(shape.radius)
    if isinstance(shape, sc.Box):
        return Box(*shape.size)
    return Cylinder(shape.radius, shape.length)


class MovingObstacles(LeafSystem):
    """A SceneGraph source of the moving obstacles, placed at the context's time.

    .. pydrake_system::

        name: MovingObstacles
        output_ports:
        - geometry_pose
        - positions
        - velocities

    `geometry_pose` (FramePoseVector): each obstacle's frame at its centre, to
    `scene_graph.get_source_pose_port(source_id)`. `positions` and `velocities`
    (3 n): the n obstacles' centres (m) and velocities (m/s), in order
    (`index` maps a geometry's id to its obstacle's place).
    """

    def __init__(self, scene_graph: SceneGraph, obstacles: Sequence[sc.Obstacle]):
        super().__init__()
        self._trajectories = [ObstacleTrajectory(ob) for ob in obstacles]
        self.source_id = scene_graph.RegisterSource("moving_obstacles")
        self._frames = []
        self.geometry_ids = []
        for ob in obstacles:
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(ob.name))
            instance = GeometryInstance(RigidTransform(), drake_shape(ob.shape), ob.name)
            instance.set_proximity_properties(ProximityProperties())
            illustration: IllustrationProperties = MakePhongIllustrationProperties(
                np.asarray(ob.color, dtype=float))
            instance.set_illustration_properties(illustration)
            instance.set_perception_properties(PerceptionProperties())  # cameras see it
            self.geometry_ids.append(
                scene_graph.RegisterGeometry(self.source_id, frame, instance))
            self._frames.append(frame)
        self.index = {gid: i for i, gid in enumerate(self.geometry_ids)}
        n = len(self._trajectories)
        time = {self.time_ticket()}
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()),
            self._calc_poses, time)
        self.DeclareVectorOutputPort("positions", BasicVector(3 * n),
                                     self._calc_positions, time)
        self.DeclareVectorOutputPort("velocities", BasicVector(3 * n),
                                     self._calc_velocities, time)

    @property
    def trajectories(self) -> list[ObstacleTrajectory]:
        return self._trajectories

    def _calc_poses(self, context, output):
        t = context.get_time()
        poses = output.get_mutable_value()
        poses.clear()
        for frame, trajectory in zip(self._frames, self._trajectories, strict=True):
            poses.set_value(frame, RigidTransform(trajectory.position(t)))

    def _calc_positions(self, context, output):
        t = context.get_time()
        output.SetFromVector(np.concatenate(
            [tr.position(t) for tr in self._trajectories]))

    def _calc_velocities(self, context, output):
        t = context.get_time()
        output.SetFromVector(np.concatenate(
            [tr.velocity(t) for tr in self._trajectories]))


def add_moving_obstacles(builder, scene_graph: SceneGraph,
                         obstacles: Sequence[sc.Obstacle]) -> MovingObstacles | None:
    """The moving obstacles' source added and connected to SceneGraph (None
    without any)."""
    if not obstacles:
        return None
    system = builder.AddSystem(MovingObstacles(scene_graph, obstacles))
    system.set_name("moving_obstacles")
    builder.Connect(system.GetOutputPort("geometry_pose"),
                    scene_graph.get_source_pose_port(system.source_id))
    return system
