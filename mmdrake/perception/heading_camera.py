"""The heading cameras: two depth cameras on the base's steered top, looking
where the base drives (ahead and astern) and up (issue 21).

The sonar ring sits at the base's height, and near the robot its cone passes
under an obstacle floating at the arm's height; the wrist camera sees only
where the gripper points. The paper's base (a Denning MRV-2, section 5.1) steers
its three wheels together and never turns its body: a plate on the body's top
turned with the steering (where the model's heading indicator sits, on the
`wheels` body) faces the direction of travel at all times. One camera there
looks along the wheels and one back (the drive reverses as often as not); tilted
up by PITCH, each sees the space the base, the turret and the arm are about to
pass through, from below the base's top to above the arm. Drake's RgbdSensor,
the wrist camera's VTK renderer and self-filter (`wrist_camera.add_depth_camera`).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from mmdrake.core.robot import RobotModel
from mmdrake.perception.wrist_camera import CAMERA_HEIGHT, CAMERA_WIDTH, add_depth_camera

FIELD_OF_VIEW = math.radians(90.0)  # rad: vertical (106 deg across)
PITCH = math.radians(20.0)  # rad: the view's elevation above the horizontal
MOUNT = (0.32, 0.66)  # m: on the wheels' frame, out from the axis (the base's edge), up
NAMES = ("heading", "astern")  # the cameras looking along the wheels' +x and -x


def camera_info() -> CameraInfo:
    return CameraInfo(CAMERA_WIDTH, CAMERA_HEIGHT, FIELD_OF_VIEW)


def mount(yaw: float, pitch: float = PITCH) -> RigidTransform:
    """A camera's pose on the wheels' frame, at MOUNT toward `yaw` about its
    axis (0: the wheels' +x): +z toward `yaw` raised by `pitch`, +x to the
    right, +y down."""
    c, s = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    z = np.array([c * cy, c * sy, s])
    x = np.array([sy, -cy, 0.0])
    R = RotationMatrix(np.column_stack([x, np.cross(z, x), z]))
    return RigidTransform(R, [MOUNT[0] * cy, MOUNT[0] * sy, MOUNT[1]])


def add_heading_cameras(builder, scene_graph, plant, robot: RobotModel,
                        keep: set) -> dict[str, RgbdSensor]:
    """Adds the two cameras (see the module docstring), by NAMES; `keep`: the
    obstacles' perception ids. Call before the context is made."""
    return {name: add_depth_camera(builder, scene_graph, plant, robot, keep, "wheels",
                                   mount(yaw), camera_info(), f"{name}_camera")
            for name, yaw in zip(NAMES, (0.0, math.pi), strict=True)}
