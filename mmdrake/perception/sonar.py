"""The ring of 24 ultrasonic sensors round the base (the paper's robot, section 1),
and a second ring of 24 at bumper height.

One sensor every 15 deg at the base's side, at SONAR_HEIGHT (the paper's ring)
and at BUMPER_HEIGHT (an addition: near the robot the upper ring's cone passes
over an obstacle lower than the base, and a sphere's top there meets it at a
grazing angle). Sensor s of the RINGS * SENSORS is ring s // SENSORS at bearing
s % SENSORS. The base translates and never turns, so each sensor's bearing is
fixed in the world. A cone beam of BEAM_WIDTH; the first echo within it gives
the range. Each ring fires in sequence, FIRED_TOGETHER opposite sensors per
firing, so a full ring every SENSORS / FIRED_TOGETHER firings; the bumper ring's
sensors firing at once sit a quarter turn from the upper ring's (no crosstalk).
A ray that meets a surface at incidence above CRITICAL_INCIDENCE reflects away
(a specular miss); a range below MIN_RANGE or beyond MAX_RANGE is no reading;
the range has Gaussian noise, seeded by the scenario's seed and the firing's
number (the same run, the same readings).
The cone is sampled by BEAM_RAYS rays, cast in closed form (`raycast`).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import LeafSystem

from mmdrake.core.robot import RobotModel
from mmdrake.perception.raycast import cast, primitive

SENSORS = 24  # (count): one every 15 deg
SONAR_HEIGHT = 0.45  # m: the transducers' height, the base's upper part (its top: 0.61)
BUMPER_HEIGHT = 0.25  # m: the second ring's height
HEIGHTS = (SONAR_HEIGHT, BUMPER_HEIGHT)  # m: the rings' heights, ring 0 the paper's
RINGS = len(HEIGHTS)  # (count)
MOUNT_RADIUS = 0.343  # m: on the base's side (its collision cylinder's radius)
BEAM_WIDTH = math.radians(26.0)  # rad: the cone's full angle
MIN_RANGE, MAX_RANGE = 0.15, 10.0  # m: the readings a sensor gives
CRITICAL_INCIDENCE = math.radians(50.0)  # rad: beyond it, a surface reflects the beam away
FIRED_TOGETHER = 2  # (count): opposite sensors fire together (no crosstalk)
NOISE_SIGMA, NOISE_PER_M = 0.01, 0.01  # m, m/m: the range's noise, sigma + per metre
BEAM_RAYS = 5  # (count): rays across the cone, in each of its two directions


def bearings() -> np.ndarray:
    """The sensors' bearings in the world (rad), sensor i of a ring at i * 15 deg."""
    return np.arange(SENSORS) * (2.0 * math.pi / SENSORS)


def sensor_bearings() -> np.ndarray:
    """The bearing of each of the RINGS * SENSORS sensors (rad)."""
    return np.tile(bearings(), RINGS)


def sensor_heights() -> np.ndarray:
    """The height of each of the RINGS * SENSORS sensors (m)."""
    return np.repeat(np.asarray(HEIGHTS, dtype=float), SENSORS)


def firing(k: int) -> list[int]:
    """The sensors fired at firing k: FIRED_TOGETHER opposite ones of each ring,
    ring r's a quarter turn on from ring r - 1's."""
    step = SENSORS // FIRED_TOGETHER
    quarter = SENSORS // 4
    return [ring * SENSORS + (k + ring * quarter) % step + j * step
            for ring in range(RINGS) for j in range(FIRED_TOGETHER)]


def _cone(bearing: float) -> np.ndarray:
    """Unit directions sampling the cone about a horizontal bearing."""
    half = BEAM_WIDTH / 2
    offsets = np.linspace(-half, half, BEAM_RAYS)
    az, el = np.meshgrid(bearing + offsets, offsets)
    az, el = az.ravel(), el.ravel()
    keep = (az - bearing) ** 2 + el ** 2 <= half * half * (1 + 1e-9)
    az, el = az[keep], el[keep]
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)


def origin(base_xy, bearing: float, height: float = SONAR_HEIGHT) -> np.ndarray:
    """Where the sensor at `bearing` and `height` sits for the base at `base_xy`."""
    return np.array([base_xy[0] + MOUNT_RADIUS * math.cos(bearing),
                     base_xy[1] + MOUNT_RADIUS * math.sin(bearing), height])


def readings(shapes, base_xy, bearing_list, rng_normals, cones=None,
             heights=None, bases=None) -> list:
    """(range or inf, index of the shape echoing or -1) of each sensor at
    `bearing_list` and `heights` (default SONAR_HEIGHT) on the base at `base_xy`
    (or each on the base at its own of `bases`), their rays cast together
    (`cones`: their `_cone`s, when computed before)."""
    cones = [_cone(b) for b in bearing_list] if cones is None else cones
    heights = [SONAR_HEIGHT] * len(cones) if heights is None else heights
    bases = [base_xy] * len(cones) if bases is None else bases
    origins = np.concatenate([np.broadcast_to(origin(xy, b, h), c.shape)
                              for xy, b, h, c in zip(bases, bearing_list, heights,
                                                     cones, strict=True)])
    t_all, cosine_all, which_all = cast(shapes, origins, np.concatenate(cones))
    out, start = [], 0
    for c, noise in zip(cones, rng_normals, strict=True):
        t = t_all[start:start + len(c)]
        echo = np.isfinite(t) & (cosine_all[start:start + len(c)]
                                 >= math.cos(CRITICAL_INCIDENCE))
        which = which_all[start:start + len(c)]
        start += len(c)
        if not echo.any():
            out.append((math.inf, -1))
            continue
        k = int(np.argmin(np.where(echo, t, np.inf)))
        r = float(t[k]) + noise * (NOISE_SIGMA + NOISE_PER_M * float(t[k]))
        out.append((r, int(which[k])) if MIN_RANGE <= r <= MAX_RANGE else (math.inf, -1))
    return out


def reading(shapes, base_xy, bearing: float, rng_normal: float, directions=None):
    """`readings` of one sensor."""
    cones = None if directions is None else [directions]
    return readings(shapes, base_xy, [bearing], [rng_normal], cones)[0]


class SonarRing(LeafSystem):
    """Fires the ring's sensors in sequence, every `period`.

    .. pydrake_system::

        name: SonarRing
        input_ports:
        - position
        - query
        output_ports:
        - readings

    `readings` (4 x RINGS * SENSORS): each sensor's last range (m; inf: no echo), the
    index of the obstacle that echoed each (-1: none; for the run's report,
    never the controller), and the base's x and y when each last fired. Firing k
    happens at time k * period, the sensors of `firing(k)`. Each step records
    where the base (and each moving obstacle) is at its firing; the ring reports
    every `report_every` firings (at firing k with k % report_every == report_step,
    after it), as a sonar board reports its sweep: the rays of the last SLOTS
    firings, every sensor's last, cast at once (the same readings as each firing
    cast alone, for less), at a step of their own.
    """

    SLOTS = SENSORS // FIRED_TOGETHER  # (count): firings in which every sensor fires once

    def __init__(self, robot: RobotModel, obstacles, *, period: float, seed: int,
                 moving=(), report_every: int = 1, report_step: int = 0):
        """`obstacles`: (GeometryId, Drake shape) of each obstacle, in order;
        `moving`: the GeometryIds of those that move (they translate)."""
        super().__init__()
        self._i_xy = (robot.q_index["base_x"], robot.q_index["base_y"])
        self._ids = [gid for gid, _ in obstacles]
        self._prims = [primitive(shape) for _, shape in obstacles]
        self._moving = [i for i, gid in enumerate(self._ids) if gid in set(moving)]
        self._period, self._seed = float(period), int(seed)
        every = max(1, int(report_every))
        self._report = (every, int(report_step) % every)
        self._bearings, self._heights = sensor_bearings(), sensor_heights()
        self._cones = [_cone(b) for b in bearings()] * RINGS
        self._position = self.DeclareVectorInputPort("position", robot.nq)
        self._query = self.DeclareAbstractInputPort("query",
                                                    AbstractValue.Make(QueryObject()))
        # [firings done, per slot: the base's x and y, each moving obstacle's p]
        self._record_state = self.DeclareDiscreteState(
            np.zeros(1 + self.SLOTS * (2 + 3 * len(self._moving))))
        n = RINGS * SENSORS
        self._state = self.DeclareDiscreteState(
            np.concatenate([np.full(n, np.inf), np.full(n, -1.0), np.zeros(2 * n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._record)
        self.DeclareStateOutputPort("readings", self._state)

    def scan(self, base_xy, poses) -> np.ndarray:
        """A full ring's readings (as the `readings` output) from `base_xy`, the
        obstacles at `poses` ((R, p) each, in order): the scan before the start,
        its noise seeded by the seed alone."""
        shapes = [(prim, R, p) for prim, (R, p) in zip(self._prims, poses, strict=True)
                  if prim is not None]
        index = [i for i, prim in enumerate(self._prims) if prim is not None]
        n = RINGS * SENSORS
        noise = np.random.default_rng((self._seed,)).standard_normal(n)
        out = np.concatenate([np.full(n, np.inf), np.full(n, -1.0),
                              np.full(n, base_xy[0]), np.full(n, base_xy[1])])
        found = [(math.inf, -1)] * n if not shapes else readings(
            shapes, base_xy, list(self._bearings), noise.tolist(), self._cones,
            list(self._heights))
        for i, (r, which) in enumerate(found):
            out[i], out[n + i] = r, (-1 if which < 0 else index[which])
        return out

    def _record(self, context, discrete_state):
        k = int(round(context.get_time() / self._period))
        q = self._position.Eval(context)
        x = discrete_state.get_mutable_vector(self._record_state).get_mutable_value()
        slot, slots = k % self.SLOTS, self.SLOTS
        x[0] = k + 1
        x[1 + slot], x[1 + slots + slot] = q[self._i_xy[0]], q[self._i_xy[1]]
        report = k % self._report[0] == self._report[1]
        query = self._query.Eval(context) if self._moving or report else None
        if self._moving:
            start = 1 + 2 * slots + 3 * len(self._moving) * slot
            for m, i in enumerate(self._moving):
                x[start + 3 * m:start + 3 * m + 3] = query.GetPoseInWorld(
                    self._ids[i]).translation()
        if report:
            out = discrete_state.get_mutable_vector(self._state).get_mutable_value()
            self._sweep(x, query, out)

    def _sweep(self, x, query, out):
        """The last SLOTS firings' readings (those recorded in `x`) into `out`."""
        done, slots = int(x[0]), self.SLOTS
        firings = range(max(0, done - slots), done)
        poses = [None if prim is None else query.GetPoseInWorld(gid)
                 for gid, prim in zip(self._ids, self._prims, strict=True)]
        poses = [None if X is None else (X.rotation().matrix(), X.translation())
                 for X in poses]
        groups = [list(firings)] if not self._moving else [[k] for k in firings]
        for group in groups:
            self._cast(x, group, poses, out)

    def _cast(self, x, group, poses, out):
        """The readings of the firings of `group` (one cast) into `out`."""
        slots, n = self.SLOTS, RINGS * SENSORS
        if self._moving:  # one firing: the moving obstacles where they were then
            start = 1 + 2 * slots + 3 * len(self._moving) * (group[0] % slots)
            poses = list(poses)
            for m, i in enumerate(self._moving):
                poses[i] = (poses[i][0], x[start + 3 * m:start + 3 * m + 3])
        bases = {k: (x[1 + k % slots], x[1 + slots + k % slots]) for k in group}
        posed = self._shapes(poses, [(bases[k], firing(k)) for k in group])
        sensors = [(k, i) for k in group for i in firing(k)]
        noise = [v for k in group for v in np.random.default_rng(
            (self._seed, k)).standard_normal(len(firing(k))).tolist()]
        found = [(math.inf, -1)] * len(sensors) if not posed else readings(
            [(prim, R, p) for prim, R, p, _ in posed], None,
            [self._bearings[i] for _, i in sensors], noise,
            [self._cones[i] for _, i in sensors], [self._heights[i] for _, i in sensors],
            bases=[bases[k] for k, _ in sensors])
        for (k, sensor), (r, which) in zip(sensors, found, strict=True):
            out[sensor] = r
            out[n + sensor] = -1 if which < 0 else posed[which][3]
            out[2 * n + sensor], out[3 * n + sensor] = bases[k]

    def _shapes(self, poses, firings):
        """The obstacles that could be in any of the firings' cones ((base_xy,
        sensors) each): (Primitive, R, p, index)."""
        out = []
        for i, prim in enumerate(self._prims):
            if prim is not None and any(self._in_reach(prim, poses[i][1], xy, fired)
                                        for xy, fired in firings):
                out.append((prim, poses[i][0], poses[i][1], i))
        return out

    def _in_reach(self, prim, p, base_xy, fired) -> bool:
        dx, dy = p[0] - base_xy[0], p[1] - base_xy[1]
        reach = math.hypot(dx, dy) - prim.bound
        if reach > MAX_RANGE:
            return False
        if reach <= MOUNT_RADIUS:
            return True
        spread = math.asin(min(1.0, prim.bound / math.hypot(dx, dy)))
        bearing = math.atan2(dy, dx)
        return any(abs((bearing - self._bearings[j] + math.pi) % (2 * math.pi) - math.pi)
                   <= spread + BEAM_WIDTH / 2 for j in fired)


def fired_since(time: float, period: float, every: int) -> list[int]:
    """The sensors fired in the `every` firings before `time`, for a system that
    samples the ring every `every` periods at the same instants."""
    k = int(round(time / period))
    return [i for j in range(max(0, k - every), k) for i in firing(j)]

