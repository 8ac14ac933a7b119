"""Whether a scene's goal can be reached at all: the suite's "unreachable" class.

Cheap necessary conditions first: the goal at or above the lowest height the arm
reaches without touching the base (`arm_reachable`: goals from 0.4 m are drawn, and
below 0.445 m none is reachable contact-free), and some collision-free base
position within the arm's reach of the goal connected to the start in the plane
(`base_reachable`): inside the room, as the pilot's maps and the final pose keep
it (the room has no walls, but its floor is the scene), and with the turret
clear, the part of the robot above the base that no arm pose moves. Then the
check itself: a collision-free final pose with the tip on the goal
(`mmdrake.sim.feasibility`, inverse kinematics with a minimum-distance
constraint), solved only when some obstacle comes within the robot's extent of
the goal (without one, the two conditions suffice), once per scene.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np

from mmdrake.core.robot import (
    BASE_RADIUS,
    MIN_CONTACT_FREE_GOAL_HEIGHT,
    REACH,
    SHOULDER_HEIGHT,
)
from mmdrake.pilot.navigator import BaseMap, goal_region
from mmdrake.sim import config as sc
from mmdrake.sim import feasibility

# No part of a robot whose tip is on the goal is farther than this from it in the plane.
ROBOT_EXTENT = REACH + BASE_RADIUS + 0.05  # m
# The turret's column round the base's axis (the model's limb_turret) up to the
# shoulder joint's top: above the base no arm pose is lower than this.
TURRET_RADIUS = 0.09  # m
TURRET_TOP = SHOULDER_HEIGHT + 0.07  # m
_SHAPES = {"Sphere": sc.Sphere, "Box": sc.Box, "Cylinder": sc.Cylinder}


def obstacles_of(data: dict) -> list[sc.Obstacle]:
    """The scene's static obstacles as scenario dataclasses (a moving one, with a
    `velocity` or a `path`, blocks no goal for good)."""
    out = []
    for ob in data["obstacles"]:
        if ob.get("velocity") is not None or ob.get("path") is not None:
            continue
        fields = {k: v for k, v in ob["shape"].items() if k != "__tag__"}
        shape = _SHAPES[ob["shape"]["__tag__"]](**fields)
        out.append(sc.Obstacle(name=ob["name"], shape=shape, position=ob["position"]))
    return out


def arm_reachable(data: dict) -> bool:
    """Whether some arm pose reaches the goal's height without touching the base
    (robot.MIN_CONTACT_FREE_GOAL_HEIGHT)."""
    return data["goal"][2] >= MIN_CONTACT_FREE_GOAL_HEIGHT


def near_goal(data: dict) -> bool:
    """Whether some obstacle's footprint (at any height) comes within ROBOT_EXTENT of
    the goal in the plane: only then can an obstacle rule out every final pose."""
    return feasibility.near_goal(obstacles_of(data), data["goal"], ROBOT_EXTENT)


def final_pose(data: dict) -> np.ndarray | None:
    """A collision-free final pose with the tip on the scene's goal, or None
    (`feasibility.final_configuration`, cached per scene)."""
    key = json.dumps({"goal": data["goal"], "obstacles": data["obstacles"],
                      "room": data["room"]["size"],
                      "start": [data["start"]["base_x"], data["start"]["base_y"]],
                      "tolerance": _tolerance(data)}, sort_keys=True)
    q = _final_pose(key)
    return None if q is None else np.array(q)


def _tolerance(data: dict) -> float:
    """The IK's tolerance along each axis: a box inside the run's sphere of success
    (stop.goal_tolerance), so that a pose found is a goal the run counts reached."""
    tolerance = data.get("stop", {}).get("goal_tolerance", sc.StopConfig().goal_tolerance)
    return tolerance / math.sqrt(3.0)


@functools.lru_cache(maxsize=512)
def _final_pose(key: str) -> tuple | None:
    d = json.loads(key)
    q = feasibility.final_configuration(obstacles_of(d), d["goal"], room=d["room"],
                                        start=d["start"], tolerance=d["tolerance"])
    return None if q is None else tuple(q.tolist())


def reachable(data: dict) -> bool:
    """The necessary conditions, then (with obstacles near the goal) a
    collision-free final pose."""
    if not (arm_reachable(data) and base_reachable(data)):
        return False
    return not near_goal(data) or final_pose(data) is not None


def base_reachable(data: dict, cell: float = 0.05) -> bool:
    """Whether a collision-free base position within reach of the goal is connected
    to the start (a flood fill over the 8-connected cells of the room, the pilot's
    maps' extent and steps): the base's footprint clear of what reaches below its
    top, and the turret's column (TURRET_RADIUS round the axis) of what reaches
    below TURRET_TOP."""
    room = data["room"]["size"][0]
    cell = max(cell, room / 400)  # at most 400 x 400 cells
    obstacles = obstacles_of(data)
    base_map = BaseMap(obstacles, 0.0, room, cell)
    turret = BaseMap(obstacles, 0.0, room, cell, top=TURRET_TOP)
    free = (base_map.clearance > 0) & (turret.clearance > TURRET_RADIUS - BASE_RADIUS)
    near = goal_region(base_map, data["goal"])
    sx, sy = data["start"]["base_x"], data["start"]["base_y"]
    i, j = base_map.index(sx, sy)
    reached = np.zeros_like(free)
    reached[i, j] = True  # the start is free by construction
    while True:
        grown = reached.copy()
        grown[1:, :] |= reached[:-1, :]
        grown[:-1, :] |= reached[1:, :]
        grown[:, 1:] |= reached[:, :-1]
        grown[:, :-1] |= reached[:, 1:]
        grown[1:, 1:] |= reached[:-1, :-1]
        grown[:-1, :-1] |= reached[1:, 1:]
        grown[1:, :-1] |= reached[:-1, 1:]
        grown[:-1, 1:] |= reached[1:, :-1]
        grown &= free
        grown[i, j] = True
        if (grown & near).any():
            return True
        if np.array_equal(grown, reached):
            return False
        reached = grown
