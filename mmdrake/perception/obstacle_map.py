"""The obstacle map the schemas read in sensed mode, fed by the sonar ring, the
wrist camera and the heading cameras (issue 21).

`ObstacleMap` holds a VoxelMap as state. Every MAP_PERIOD it takes the sonar
firings since the last (and, half a period later, the cameras' images, so no one
control step does both): an echo at range r clears the beam's cone up to r (a
beam that returns at r met nothing before it; no echo clears it over
MISS_CLEAR) and puts in the cap at r across SECTOR about the beam's axis and
the beam's height (`voxel_map.cap`; the beam gives no direction within it: the
echo is put near the axis, and the neighbours' beams, which overlap it, clear
what is empty). The bumper ring's echo (`sonar.BUMPER_HEIGHT`) is put at its
axis's height only, with no column above (the base's side it guards is
upright: an echo's height matters not to it, and its neighbours' beams clear
within CLEAR_ELEVATION of that height), at the cone's edge toward a neighbour
that read a surface nearer (`_shift`), and clears its cone to BUMPER_MARGIN
short of the echo. For each camera's image it takes out the map points the
image shows empty (nearer the camera than what their pixel measured, by more
than CLEAR_TOLERANCE: `DepthProjection.free`) and puts in the image's points
(one per CAMERA_CELL, finer than the sonar's: `voxel_map`). Its
`proximity` output is the avoid schema's `Proximity` computed from the map
instead of the obstacles: the signed distances of the map points near the robot
to the robot's geometries (`point_distance`, SceneGraph's
`ComputeSignedDistanceToPoint` in closed form, vectorised), and per geometry
the closest point in each direction (directions within REGION_ANGLE of a
closer pair's are one region, as one obstacle's nearest point): the same
pairs, so the reactive core is unchanged. The robot's self pairs come from the
ground-truth query (the robot knows its own pose).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Capsule, Cylinder, QueryObject, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem
from pydrake.systems.sensors import ImageDepth32F

from mmdrake.core.avoid_static_obstacle import Proximity
from mmdrake.core.optional_input import OptionalInput
from mmdrake.core.robot import RobotModel
from mmdrake.perception import heading_camera, sonar
from mmdrake.perception.point_distance import shape_params, signed_distances
from mmdrake.perception.voxel_map import CAMERA_VOXEL, VOXEL, Cone, VoxelMap, cap
from mmdrake.perception.wrist_camera import CAMERA_PERIOD, DepthProjection

# s: the map takes in the sensors' news this often (the camera's period: with the
# pilot's checks, one unrestricted update at once)
MAP_PERIOD = CAMERA_PERIOD

REGION_ANGLE = math.radians(60.0)  # rad: a geometry's pairs nearer in direction: one region
MAX_REGIONS = 4  # (count): regions kept per robot geometry
SECTOR = math.radians(7.5)  # rad: an echo's points span this azimuth about the beam's axis
MISS_CLEAR = (0.3, 2.0)  # m: no echo clears the beam between these (not its blind zone)
# rad: a beam clears the map this far above and below its axis only: what its
# cone's rim grazes (an obstacle hanging just above it) stays in the map
CLEAR_ELEVATION = math.radians(6.5)
# m: a neighbouring sensor's range this much shorter shows the echo came from
# the side of the cone toward it (about 2 sigma of the range noise near the base)
NEARER = 0.03
# m: a bumper ring's echo at r clears its cone up to r less this (3 sigma of
# the range noise near the base; a cell, VOXEL, for the upper ring's): the
# points an earlier echo put in front of a surface go before the base is at
# them, in the sensors' blind zone
BUMPER_MARGIN = 0.04
MAP_RANGE = 3.0  # m: farther sonar echoes only carve the map (they put no points in)
SONAR_Z_RANGE = (0.02, 0.65)  # m: the heights of a sonar echo's points (the base's)
# m: the velocity damper's clearance from the map's points (OBSTACLE_MARGIN in truth
# mode): the map keeps one point a cell, and a surface between two cells' points
# lies nearer than either; much more holds the base off the sonar's spurious points
DAMPER_MARGIN = 0.02
# m: a map point this much nearer a camera than the depth its pixel (and the
# pixel's neighbours) measured lies in space the camera sees empty: it goes
CLEAR_TOLERANCE = VOXEL
# m: the cell the cameras' points are kept in (VOXEL: in the sonar's cells, the
# first point of either kept)
CAMERA_CELL = CAMERA_VOXEL
SEEN_TOLERANCE = 0.03  # m: a camera point this near an obstacle's surface has seen it
SEEN_SAMPLES = 300  # (count): an image's new points checked for the obstacles seen, at most


def _shift(readings, i: int, r: float) -> float:
    """Where in sensor i's cone its echo at r is put, from its axis (rad): at the
    cone's edge (its SECTOR within it) toward a neighbour in its ring that read
    a surface nearer by over NEARER (moved to where the base was at this
    firing). A convex surface's nearest point lies toward the beam that read it
    nearest: another beam meets it first at its cone's edge on that side."""
    n = sonar.RINGS * sonar.SENSORS
    ring, j = divmod(i, sonar.SENSORS)
    shift = 0.0
    for side in (1, -1):
        k = ring * sonar.SENSORS + (j + side) % sonar.SENSORS
        if not math.isfinite(readings[k]):
            continue
        b = (j + side) * 2 * math.pi / sonar.SENSORS
        moved = ((readings[2 * n + i] - readings[2 * n + k]) * math.cos(b)
                 + (readings[3 * n + i] - readings[3 * n + k]) * math.sin(b))
        if readings[k] - moved < r - NEARER:
            shift += side * (sonar.BEAM_WIDTH - SECTOR) / 2
    return shift


def sonar_schedule(period: float) -> tuple[int, int]:
    """(every, step): the map takes in the rings' echoes every `every` control
    periods, at the period's step `step` (two after the pilot's check at step 0,
    which does the navigator's work; the ring reports the step before)."""
    every = max(1, int(round(MAP_PERIOD / period)))
    return every, every // 4


def take_in_image(m: VoxelMap, depth: np.ndarray, X_WC, projection, query,
                  obstacle_index: dict, near=None) -> VoxelMap:
    """The map `m` with a depth image (its pixels `depth`, the camera at `X_WC`)
    taken in: the map points it shows empty out (nearer the camera than their
    pixel by over CLEAR_TOLERANCE), its points in (one per CAMERA_CELL), and the
    obstacles some of its new points lie on seen (`obstacle_index`: a geometry's
    id value to its index; SEEN_SAMPLES of them at most, through `query`).
    `near`, a function of points (N x 3) to booleans, keeps the change to the
    points it holds (None: all)."""
    keep = (lambda p: np.ones(len(p), dtype=bool)) if near is None else near
    points = projection.points(depth, X_WC)
    if len(m):
        m = m.without(projection.free(m.points, depth, X_WC, CLEAR_TOLERANCE)
                      & keep(m.points))
    before = len(m)
    m = m.added(points[keep(points)], cell=CAMERA_CELL)
    if len(m) == before or len(m.seen) == len(obstacle_index):
        return m
    seen = set()
    new = m.points[before:]
    for p in new[::max(1, len(new) // SEEN_SAMPLES)]:
        for d in query.ComputeSignedDistanceToPoint(p, SEEN_TOLERANCE):
            index = obstacle_index.get(d.id_G.get_value())
            if index is not None:
                seen.add(index)
    return m.added((), seen) if seen else m


class MapRegion:
    """Stands in for an obstacle's GeometryId in a Proximity pair from the map."""

    __slots__ = ("_value",)

    def __init__(self, value: int):
        self._value = value

    def get_value(self) -> int:
        return self._value


REGIONS = [MapRegion(-1 - j) for j in range(MAX_REGIONS)]
REGION_NAMES = {region: f"map_{j}" for j, region in enumerate(REGIONS)}


def _bound(shape) -> float:
    """The radius of a sphere about the geometry's origin holding it."""
    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Capsule):
        return shape.radius() + shape.length() / 2
    if isinstance(shape, Cylinder):
        return math.hypot(shape.radius(), shape.length() / 2)
    return 0.5


def _column(points: np.ndarray, apex, r: float) -> np.ndarray:
    """Above an echo's cap, up to SONAR_Z_RANGE's top: what echoes at the base's
    height is taken to stand up to the base's top (the beam sees no higher near
    the robot, where the base and the turret meet it)."""
    if not len(points):
        return points
    top = points[:, 2].max()
    heights = np.arange(top + VOXEL, SONAR_Z_RANGE[1] + 1e-9, VOXEL)
    if not len(heights):
        return np.zeros((0, 3))
    row = points[np.abs(points[:, 2] - apex[2]) <= VOXEL / 2][:, :2]
    if not len(row):
        row = points[:, :2]
    return np.column_stack([np.repeat(row, len(heights), axis=0),
                            np.tile(heights, len(row))])


class ObstacleMap(LeafSystem):
    """The sensed map and the Proximity read from it (see the module docstring).

    .. pydrake_system::

        name: ObstacleMap
        input_ports:
        - sonar
        - query
        - truth_proximity
        - camera_depth (optional)
        - camera_pose (optional)
        - heading_depth (optional)
        - heading_pose (optional)
        - astern_depth (optional)
        - astern_pose (optional)
        output_ports:
        - proximity
        - map

    `sonar`: the SonarRing's readings; `query`: SceneGraph's QueryObject (the
    robot's geometry only, and the camera's pose); `truth_proximity`: the
    ground-truth Proximity, of which only the robot's self pairs are used;
    `camera_depth` (ImageDepth32F) and `camera_pose` (RigidTransform, the depth
    camera's pose in the world): the wrist camera; `heading_*` and `astern_*`:
    the heading cameras' (`heading_camera`). `map`: the VoxelMap.
    """

    def __init__(self, robot: RobotModel, robot_geometries: dict, inspector,
                 obstacle_ids, *, influence: float, period: float, start_scan=None):
        """`start_scan`: a full ring's readings before the start (`SonarRing.scan`),
        the map's first content, or None (an empty map)."""
        super().__init__()
        self._influence, self._period = float(influence), float(period)
        self._every, sonar_step = sonar_schedule(period)
        self._geometries = [(gid, info.name, *shape_params(inspector.GetShape(gid)))
                            for gid, info in robot_geometries.items()]
        self._bounds = np.array([_bound(inspector.GetShape(gid))
                                 for gid in robot_geometries])
        self._obstacle_index = {gid.get_value(): i for i, gid in enumerate(obstacle_ids)}
        self._bearings, self._heights = sonar.sensor_bearings(), sonar.sensor_heights()
        cameras = [("camera", DepthProjection())] + [
            (name, DepthProjection(heading_camera.camera_info()))
            for name in heading_camera.NAMES]
        self._sonar = self.DeclareVectorInputPort("sonar", 4 * sonar.RINGS * sonar.SENSORS)
        self._query = self.DeclareAbstractInputPort("query",
                                                    AbstractValue.Make(QueryObject()))
        self._truth = self.DeclareAbstractInputPort("truth_proximity",
                                                    AbstractValue.Make(Proximity()))
        self._cameras = [(OptionalInput(self.DeclareAbstractInputPort(
            f"{name}_depth", AbstractValue.Make(ImageDepth32F()))),
            OptionalInput(self.DeclareAbstractInputPort(
                f"{name}_pose", AbstractValue.Make(RigidTransform()))), projection)
            for name, projection in cameras]
        first = VoxelMap() if start_scan is None else self._add_sonar(
            VoxelMap(), start_scan, range(sonar.RINGS * sonar.SENSORS))
        self.latest, self.updates = first, 0
        self.history: list[tuple[float, VoxelMap]] = [(0.0, first)]
        self._map = self.DeclareAbstractState(AbstractValue.Make(first))
        # The rings' echoes and the cameras' images taken in half a map period
        # apart, and neither at the pilot's checks (at whole map periods, where the
        # navigator's plans are made): a map update's work over two control steps
        # that do no other heavy work.
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            self._every * period, sonar_step * period, self._update)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            self._every * period, ((sonar_step + self._every // 2) % self._every) * period,
            self._update_cameras)
        self.DeclareStateOutputPort("map", self._map)
        self.DeclareAbstractOutputPort(
            "proximity", lambda: AbstractValue.Make(Proximity()), self._calc_proximity,
            {self.abstract_state_ticket(self._map), self._query.ticket(),
             self._truth.ticket()})

    def map_in(self, context) -> VoxelMap:
        """The map in this system's `context`."""
        return context.get_abstract_state(self._map).get_value()

    def start_with(self, context, m: VoxelMap):
        """Makes `m` the map at the start, in `context` (before the simulation)."""
        context.get_mutable_abstract_state(self._map).set_value(m)
        self.latest = m
        self.history[0] = (0.0, m)

    def _update(self, context, state):
        t = context.get_time()
        before = context.get_abstract_state(self._map).get_value()
        fired = sonar.fired_since(t, self._period, self._every)
        m = self._add_sonar(before, self._sonar.Eval(context), fired)
        self.updates += 1
        return self._store(t, before, m, state)

    def _update_cameras(self, context, state):
        m = before = context.get_abstract_state(self._map).get_value()
        for camera in self._cameras:
            if camera[0].has_value(context):
                m = self._add_camera(context, m, *camera)
        return self._store(context.get_time(), before, m, state)

    def _store(self, t: float, before: VoxelMap, m: VoxelMap, state):
        # For the run's report, the pilot's navigator and the recording, as the
        # monitor's log.
        if m is not self.latest:
            self.history.append((t, m))
        self.latest = m
        if m is before:  # unchanged: writing it back would recompute the step
            return EventStatus.DidNothing()
        state.get_mutable_abstract_state(self._map).set_value(m)
        return EventStatus.Succeeded()

    def _add_sonar(self, m: VoxelMap, readings, fired) -> VoxelMap:
        n = sonar.RINGS * sonar.SENSORS
        half = sonar.BEAM_WIDTH / 2
        edits = []
        for i in fired:
            r = readings[i]
            bearing = self._bearings[i]
            apex = sonar.origin((readings[2 * n + i], readings[3 * n + i]), bearing,
                                self._heights[i])
            bumper = i >= sonar.SENSORS
            if not math.isfinite(r):
                edits.append(Cone(apex, bearing, half, MISS_CLEAR[1], MISS_CLEAR[0],
                                  CLEAR_ELEVATION))
                continue
            edits.append(Cone(apex, bearing, half, r, elevation=CLEAR_ELEVATION,
                              margin=BUMPER_MARGIN if bumper else VOXEL))
            if r > MAP_RANGE:
                continue
            seen = () if readings[n + i] < 0 else (int(readings[n + i]),)
            if bumper:  # the axis's row, toward a neighbour that read nearer
                edits.append((cap(apex, bearing + _shift(readings, i, r), SECTOR / 2,
                                  0.0, r, SONAR_Z_RANGE), seen))
                continue
            points = cap(apex, bearing, SECTOR / 2, half, r, SONAR_Z_RANGE)
            edits.append((np.concatenate([points, _column(points, apex, r)]), seen))
        return m.edited(edits)

    def _add_camera(self, context, m: VoxelMap, depth_in, pose_in,
                    projection) -> VoxelMap:
        return take_in_image(m, depth_in.port.Eval(context).data,
                             pose_in.port.Eval(context), projection,
                             self._query.Eval(context), self._obstacle_index)

    def _calc_proximity(self, context, output):
        m = context.get_abstract_state(self._map).get_value()
        truth = self._truth.Eval(context)
        prox = Proximity()
        for name in ("self_distance", "self_ids", "self_parts", "self_points",
                     "self_normal"):
            setattr(prox, name, getattr(truth, name))
        if len(m):
            self._map_pairs(self._query.Eval(context), m, prox)
        output.set_value(prox)

    def _map_pairs(self, query, m: VoxelMap, prox: Proximity):
        """Per robot geometry, the map's closest point in each region in range."""
        influence = self._influence
        poses = [query.GetPoseInWorld(gid) for gid, *_ in self._geometries]
        centres = np.array([X.translation() for X in poses])
        reach = self._bounds + influence
        pts = m.points
        lo, hi = (centres - reach[:, None]).min(0), (centres + reach[:, None]).max(0)
        pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
        if not len(pts):
            return
        d2 = ((pts[:, None, :] - centres[None, :, :]) ** 2).sum(-1)
        near = d2 <= reach[None, :] ** 2
        cos_region = math.cos(REGION_ANGLE)
        for j in np.flatnonzero(near.any(0)):
            gid, part, kind, dims = self._geometries[j]
            R = poses[j].rotation().matrix()
            p_G = (pts[near[:, j]] - centres[j]) @ R
            d, witness, grad = signed_distances(kind, dims, p_G)
            inside = d < influence
            if not inside.any():
                continue
            d, witness, n_away = d[inside], witness[inside], -(grad[inside] @ R.T)
            order = np.argsort(d, kind="stable")
            d, witness, n_away = d[order], witness[order], n_away[order]
            left = np.ones(len(d), dtype=bool)
            for region in REGIONS:
                k = int(np.argmax(left))
                prox.distance.append(float(d[k]))
                prox.robot_id.append(gid)
                prox.part.append(part)
                prox.obstacle_id.append(region)
                prox.obstacle.append(REGION_NAMES[region])
                prox.p_GC.append(witness[k])
                prox.n_away.append(n_away[k])
                left &= n_away @ n_away[k] <= cos_region
                if not left.any():
                    break
