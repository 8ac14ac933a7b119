"""The heading cameras' look around before the start (issue 21).

Before the start the map holds only the sonar ring's scan, which sees what
reaches down to the rings' heights; the heading cameras see only along the
wheels. An obstacle beside the base above the upper ring (a sphere hanging at
the base's top, beside the direction the base first drives) is then unknown
until the base's rim is at it, outside every camera's view (bench spheres seed
1003 touched one by 3 cm). So, as the sonar ring scans once before it moves,
the robot turns its wheels a half turn in place before the start (the MRV-2's
synchronized steering turns them without the body, and the cameras' plate with
them) and the cameras take an image every TURN_STEP: with two cameras looking
opposite ways, a view all round. The images go into the map as a camera's image
in the run does (`ObstacleMap`: the points they show empty out, theirs in),
within `reach` of the base's axis only (what is already in the schemas'
influence of the base's side: farther obstacles the heading cameras see as the
base drives toward them, and knowing them from the start changed the routes
the schemas took through floating spheres, some into local minima). The
wheels' turn is not simulated: the run starts with the wheels where the
scenario puts them, and the start's map has the images in.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from mmdrake.perception.obstacle_map import take_in_image
from mmdrake.perception.voxel_map import VoxelMap
from mmdrake.perception.wrist_camera import DepthProjection

# rad: the wheels' steps over the half turn (each camera sees 106 deg across:
# the images overlap, and nearer the base's rim, where a camera on the rim sees
# only ahead, the next step's view takes what this one's misses)
TURN_STEP = math.radians(30.0)
TURNS = tuple(k * TURN_STEP for k in range(int(round(math.pi / TURN_STEP))))


def images(sensor, root_context, query) -> list:
    """The depth images (ImageDepth32F, X_WC) the heading camera `sensor` (an
    RgbdSensor on the wheels) takes as the wheels turn through TURNS from where
    they are in `root_context`, rendered through `query` (its QueryObject)."""
    context = sensor.GetMyContextFromRoot(root_context)
    X_PC = sensor.default_X_PB()
    X_WP = sensor.body_pose_in_world_output_port().Eval(context).multiply(X_PC.inverse())
    camera = sensor.default_depth_render_camera()
    world = query.inspector().world_frame_id()
    out = []
    for turn in TURNS:
        X_WW = X_WP.multiply(RigidTransform(RotationMatrix.MakeZRotation(turn)))
        X_WC = X_WW.multiply(X_PC)
        out.append((query.RenderDepthImage(camera, world, X_WC), X_WC))
    return out


def _within(points: np.ndarray, axis, reach: float) -> np.ndarray:
    """Which `points` (N x 3) lie within `reach` of the vertical `axis` (x, y)."""
    return np.hypot(points[:, 0] - axis[0], points[:, 1] - axis[1]) <= reach


def take_in(m: VoxelMap, shots, projection: DepthProjection, query,
            obstacle_ids, axis, reach: float) -> VoxelMap:
    """The map `m` with the images `shots` ((image, X_WC) each) in, as the
    ObstacleMap takes a camera's image in (`obstacle_map.take_in_image`), within
    `reach` of the base's `axis` (x, y)."""
    index = {gid.get_value(): i for i, gid in enumerate(obstacle_ids)}
    for image, X_WC in shots:
        m = take_in_image(m, image.data, X_WC, projection, query, index,
                          near=lambda p: _within(p, axis, reach))
    return m
