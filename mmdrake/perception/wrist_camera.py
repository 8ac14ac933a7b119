"""The wrist depth camera: Drake's RgbdSensor on the gripper, rendered by VTK.

A small depth image (CAMERA_WIDTH x CAMERA_HEIGHT) looking along the gripper's
axis, from its side, rendered headless (`MakeRenderEngineVtk`, EGL). Only the
obstacles keep the perception role: the robot's own geometry and the floor are
taken out of it, so the camera never returns the robot itself (a perfect
self-filter, from the robot's model) nor the known floor. `depth_points` turns
an image into world points.
"""

from __future__ import annotations

import math
import os

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    Role,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from mmdrake.core.robot import RobotModel

CAMERA_WIDTH, CAMERA_HEIGHT = 64, 48  # pixels
FIELD_OF_VIEW = math.radians(60.0)  # rad: vertical
DEPTH_NEAR, DEPTH_FAR = 0.05, 3.0  # m: the depths it measures
CAMERA_PERIOD = 0.1  # s: one image every this long (10 Hz)
RENDERER = "mmdrake_vtk"
# Mesa's software rasterizer (llvmpipe, what EGL renders with on a machine without
# a GPU) hands each image to worker threads; for images this small the hand-off
# costs more than it saves and gives the control step late renders. None: render
# in the calling thread. A value the user set is kept.
RASTERIZER_THREADS = "0"
# On the gripper's side, looking along its axis (the camera's +z is the gripper's).
X_GRIPPER_CAMERA = RigidTransform([0.0, 0.06, 0.05])


def camera_info() -> CameraInfo:
    return CameraInfo(CAMERA_WIDTH, CAMERA_HEIGHT, FIELD_OF_VIEW)


def add_wrist_camera(builder, scene_graph, plant, robot: RobotModel,
                     keep: set) -> RgbdSensor:
    """Adds the renderer and the camera; every geometry outside `keep` (the
    obstacles' ids) loses the perception role. Call before the context is made."""
    return add_depth_camera(builder, scene_graph, plant, robot, keep, "gripper",
                            X_GRIPPER_CAMERA, camera_info(), "wrist_camera")


def add_depth_camera(builder, scene_graph, plant, robot: RobotModel, keep: set,
                     body: str, X_BC: RigidTransform, info: CameraInfo,
                     name: str) -> RgbdSensor:
    """A depth camera `name` at `X_BC` on the robot's `body` (its +z the view),
    rendered by the shared VTK renderer; every geometry outside `keep` loses the
    perception role. Call before the context is made."""
    inspector = scene_graph.model_inspector()
    for gid in inspector.GetAllGeometryIds(Role.kPerception):
        if gid not in keep:
            scene_graph.RemoveRole(plant.get_source_id(), gid, Role.kPerception)
    if not scene_graph.HasRenderer(RENDERER):
        os.environ.setdefault("LP_NUM_THREADS", RASTERIZER_THREADS)
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    clipping = ClippingRange(DEPTH_NEAR / 2, DEPTH_FAR * 2)
    core = RenderCameraCore(RENDERER, info, clipping, RigidTransform())
    depth = DepthRenderCamera(core, DepthRange(DEPTH_NEAR, DEPTH_FAR))
    frame = plant.GetBodyByName(body, robot.instance)
    sensor = builder.AddSystem(RgbdSensor(
        plant.GetBodyFrameIdOrThrow(frame.index()), X_BC, depth, show_window=False))
    sensor.set_name(name)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


class DepthProjection:
    """Pixel rays of the camera, computed once: `points(depth, X_WC)`."""

    def __init__(self, info: CameraInfo | None = None, stride: int = 1):
        info = info or camera_info()
        self._intrinsics = (info.focal_x(), info.focal_y(), info.center_x(),
                            info.center_y(), info.width(), info.height())
        u, v = np.meshgrid(np.arange(0, info.width(), stride),
                           np.arange(0, info.height(), stride))
        self._u, self._v = u.ravel(), v.ravel()
        self._rays = np.stack([(self._u - info.center_x()) / info.focal_x(),
                               (self._v - info.center_y()) / info.focal_y(),
                               np.ones(self._u.size)], axis=1)

    def points(self, depth: np.ndarray, X_WC: RigidTransform) -> np.ndarray:
        """World points (N x 3) of the pixels with a measured depth."""
        z = np.asarray(depth).reshape(depth.shape[0], depth.shape[1])[self._v, self._u]
        ok = np.isfinite(z) & (z >= DEPTH_NEAR) & (z <= DEPTH_FAR)
        p_C = self._rays[ok] * z[ok, None]
        return p_C @ X_WC.rotation().matrix().T + X_WC.translation()

    def free(self, points: np.ndarray, depth: np.ndarray, X_WC: RigidTransform,
             tolerance: float) -> np.ndarray:
        """Which world `points` (N x 3) the image shows empty: in view, and nearer
        the camera than what its pixel and that pixel's neighbours measured, less
        `tolerance` (a pixel that returned nothing shows its ray empty up to
        DEPTH_FAR; one too near, nothing)."""
        fx, fy, cx, cy, width, height = self._intrinsics
        image = np.asarray(depth, dtype=float).reshape(depth.shape[0], depth.shape[1])
        image = np.where(np.isnan(image) | (image < DEPTH_NEAR), 0.0,
                         np.minimum(image, DEPTH_FAR))
        padded = np.pad(image, 1, mode="edge")
        nearest = np.min([padded[i:i + height, j:j + width]
                          for i in range(3) for j in range(3)], axis=0)
        p_C = (np.asarray(points) - X_WC.translation()) @ X_WC.rotation().matrix()
        z = p_C[:, 2]
        front = z > DEPTH_NEAR
        u = np.full(len(z), -1, dtype=np.int64)
        v = np.full(len(z), -1, dtype=np.int64)
        u[front] = np.floor(fx * p_C[front, 0] / z[front] + cx + 0.5)
        v[front] = np.floor(fy * p_C[front, 1] / z[front] + cy + 0.5)
        inside = front & (u >= 0) & (u < width) & (v >= 0) & (v < height)
        out = np.zeros(len(z), dtype=bool)
        out[inside] = z[inside] < nearest[v[inside], u[inside]] - tolerance
        return out


def warm_up(query, size):
    """Renders one depth image of the floor [0, size[0]] x [0, size[1]] (m) from
    above with the cameras' renderer, through `query` (the simulator's context's
    QueryObject: each context has its own copy of the renderer). VTK's first
    images (its pipeline, each geometry's first draw) take tens of ms; made here,
    before the start, they fall in no control step. The cameras' images after it
    are the same. Returns the image (an ImageDepth32F)."""
    half = 0.5 * max(size[0], size[1]) + 1.0
    height = half + 3.0  # above the tallest obstacle the scenes have
    core = RenderCameraCore(RENDERER, CameraInfo(CAMERA_WIDTH, CAMERA_HEIGHT,
                                                 math.radians(100.0)),
                            ClippingRange(0.5, 2.0 * height), RigidTransform())
    camera = DepthRenderCamera(core, DepthRange(1.0, 1.5 * height))
    down = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]))
    X_WC = RigidTransform(down, [0.5 * size[0], 0.5 * size[1], height])
    return query.RenderDepthImage(camera, query.inspector().world_frame_id(), X_WC)
