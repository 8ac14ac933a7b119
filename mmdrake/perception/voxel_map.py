"""The obstacle map: the sensed points, one per cell, with distance queries.

A sonar echo's points are kept one per VOXEL cell (they stand for a cone's cap:
the beam gives no direction within it), a camera's one per CAMERA_VOXEL cell, in
cells keyed apart. The map's distance to the robot is its nearest kept point's,
and a surface lies nearer than that between the points kept on it (beside a
convex part, by up to about the points' spacing where the surface's nearest
point falls between them): the cameras' finer cell keeps that excess within
the velocity damper's margin over the truth's (`obstacle_map.DAMPER_MARGIN`).

A value (each change makes a new map), so it can sit in a Drake state and be
copied with a context: `added` puts points in (the first in each cell),
`carved` takes out the cells a sonar's echo shows empty (closer than the echo
within its cone: a beam that returns at range r met nothing before it), `near`
and `distance` query it. `seen` holds the indices of the scenario's obstacles
some sensor has returned (the run's report, never the controller).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

VOXEL = 0.08  # m: the map's cell for the sonar's echoes (one point kept in each)
CAMERA_VOXEL = 0.05  # m: the map's cell for the cameras' points
_OFFSET = 1 << 20  # cells: the keys' offset (the map spans +-52 km)


def _keys(cells: np.ndarray) -> np.ndarray:
    c = cells.astype(np.int64) + _OFFSET
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


class Cone(NamedTuple):
    """A sonar's cone that `VoxelMap.carved` empties: from `apex` about the
    horizontal `bearing`, within `half_angle` in azimuth and `elevation` (None:
    the same) in elevation, from `from_range` to `free_range` less `margin` (m)."""

    apex: tuple
    bearing: float
    half_angle: float
    free_range: float
    from_range: float = 0.0
    elevation: float | None = None
    margin: float = VOXEL


class _Cones(NamedTuple):
    """The cones' fields as arrays, one entry a cone."""

    apex: np.ndarray
    bearing: np.ndarray
    half: np.ndarray
    el_half: np.ndarray
    limit: np.ndarray  # free_range less margin
    start: np.ndarray  # from_range

    @classmethod
    def of(cls, cones: list) -> _Cones:
        return cls(np.array([np.asarray(c.apex, dtype=float) for c in cones]),
                   np.array([c.bearing for c in cones]),
                   np.array([c.half_angle for c in cones]),
                   np.array([c.half_angle if c.elevation is None else c.elevation
                             for c in cones]),
                   np.array([c.free_range - c.margin for c in cones]),
                   np.array([c.from_range for c in cones]))


def _candidates(points: np.ndarray, c: _Cones) -> tuple[np.ndarray, np.ndarray]:
    """(point, cone) index pairs that may lie inside: within the cone's range and
    angles, by bounds a little wide (products, no angles), so the exact test of
    `_members` decides."""
    limit = c.limit + 1e-6
    # Beyond 80 deg a tangent bounds nothing: such a cone's angles are not bounded.
    wide_az, wide_el = c.half >= 1.4, c.el_half >= 1.4
    tan_az = np.tan(np.where(wide_az, 0.0, c.half)) * 1.001
    tan_el = np.tan(np.where(wide_el, 0.0, c.el_half)) * 1.001
    vx = points[:, :1] - c.apex[:, 0]
    vy = points[:, 1:2] - c.apex[:, 1]
    vz = points[:, 2:] - c.apex[:, 2]
    h2 = vx * vx + vy * vy
    cos_b, sin_b = np.cos(c.bearing), np.sin(c.bearing)
    ahead = vx * cos_b + vy * sin_b
    side = vy * cos_b - vx * sin_b
    near = ((h2 + vz * vz < limit * limit)
            & (((ahead > -1e-9) & (np.abs(side) <= ahead * tan_az + 1e-9)) | wide_az)
            & ((vz * vz <= h2 * tan_el * tan_el + 1e-12) | wide_el))
    return np.nonzero(near)


def _members(points: np.ndarray, cones: list) -> list[np.ndarray]:
    """For each cone, the indices of `points` inside it (ascending): the exact
    test on the candidate pairs, all cones' at once."""
    if not cones or not len(points):
        return [np.zeros(0, dtype=np.intp) for _ in cones]
    c = _Cones.of(cones)
    pi, ci = _candidates(points, c)
    v = points[pi] - c.apex[ci]
    rho = np.hypot(v[:, 0], v[:, 1])
    az = (np.arctan2(v[:, 1], v[:, 0]) - c.bearing[ci] + math.pi) % (2 * math.pi) - math.pi
    el = np.arctan2(v[:, 2], rho)
    r = np.hypot(rho, v[:, 2])
    inside = ((np.abs(az) <= c.half[ci]) & (np.abs(el) <= c.el_half[ci])
              & (r < c.limit[ci]) & (r >= c.start[ci]))
    pi, ci = pi[inside], ci[inside]
    order = np.argsort(ci, kind="stable")
    bounds = np.searchsorted(ci[order], np.arange(len(cones) + 1))
    pi = pi[order]
    return [pi[bounds[j]:bounds[j + 1]] for j in range(len(cones))]


class VoxelMap:
    """Sensed points: `points` (N x 3, one in a cell), `keys` their cells."""

    __slots__ = ("keys", "points", "seen")

    def __init__(self, keys=None, points=None, seen: frozenset = frozenset()):
        self.keys = np.zeros(0, dtype=np.int64) if keys is None else keys
        self.points = np.zeros((0, 3)) if points is None else points
        self.seen = seen

    def __len__(self) -> int:
        return len(self.keys)

    def __deepcopy__(self, memo) -> VoxelMap:
        """Itself: a map is never changed in place."""
        return self

    def added(self, points: np.ndarray, seen=(), cell: float = VOXEL) -> VoxelMap:
        """The map with `points` (N x 3) in (one per `cell`: VOXEL, or another
        size, whose cells are keyed apart from VOXEL's) and `seen` obstacles."""
        seen = self.seen | frozenset(seen)
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if not len(points):
            return self if seen == self.seen else VoxelMap(self.keys, self.points, seen)
        cells = np.floor(points / cell)
        keys, first = np.unique(_keys(cells), return_index=True)
        if cell != VOXEL:  # the other cells' keys: negative
            keys = -1 - keys
        new = ~np.isin(keys, self.keys, assume_unique=True)
        if not new.any():
            return self if seen == self.seen else VoxelMap(self.keys, self.points, seen)
        return VoxelMap(np.concatenate([self.keys, keys[new]]),
                        np.concatenate([self.points, points[first[new]]]), seen)

    def carved(self, apex, bearing: float, half_angle: float,
               free_range: float, from_range: float = 0.0,
               elevation: float | None = None, margin: float = VOXEL) -> VoxelMap:
        """The map without its points inside the cone from `apex` about the
        horizontal `bearing` (half angle `half_angle` in azimuth, `elevation`, or
        the same, in elevation), from `from_range` to `free_range` less `margin`."""
        return self.edited([Cone(apex, bearing, half_angle, free_range, from_range,
                                 elevation, margin)])

    def edited(self, edits) -> VoxelMap:
        """The map after `edits` in their order: each a Cone, whose points it takes
        out (`carved`), or (points, seen), which it puts in (`added`, VOXEL cells).

        The same map as the edits made one at a time, for less: every point is
        tested against every cone in one pass (whether a point lies in a cone does
        not depend on the map), and only the order of removals and insertions is
        kept one edit at a time (a cone takes out what earlier edits put in, an
        insertion fills the cells earlier cones emptied)."""
        cones, batches, seen, ops = [], [self.points], self.seen, []
        keys = [self.keys]
        start = len(self.keys)
        for e in edits:
            if isinstance(e, Cone):
                ops.append((True, len(cones)))
                cones.append(e)
                continue
            points = np.asarray(e[0], dtype=float).reshape(-1, 3)
            seen = seen | frozenset(e[1])
            if len(points):
                k, first = np.unique(_keys(np.floor(points / VOXEL)), return_index=True)
                ops.append((False, (start, start + len(k))))
                keys.append(k)
                batches.append(points[first])
                start += len(k)
        all_keys, points = np.concatenate(keys), np.concatenate(batches)
        members = _members(points, cones)
        alive = np.zeros(len(all_keys), dtype=bool)
        alive[:len(self.keys)] = True
        occupied = set(self.keys.tolist())
        key_list = all_keys.tolist()
        changed = False
        for is_cone, arg in ops:
            if is_cone:
                gone = members[arg][alive[members[arg]]]
                if gone.size:
                    alive[gone] = False
                    occupied.difference_update(all_keys[gone].tolist())
                    changed = True
                continue
            for i in range(*arg):
                if key_list[i] not in occupied:
                    occupied.add(key_list[i])
                    alive[i] = True
                    changed = True
        if not changed:
            return self if seen == self.seen else VoxelMap(self.keys, self.points, seen)
        return VoxelMap(all_keys[alive], points[alive], seen)

    def without(self, drop: np.ndarray) -> VoxelMap:
        """The map without the points where `drop` (N booleans) holds."""
        if not drop.any():
            return self
        keep = ~drop
        return VoxelMap(self.keys[keep], self.points[keep], self.seen)

    def near(self, centre, radius: float) -> np.ndarray:
        """The points within `radius` of `centre` (M x 3)."""
        d = self.points - np.asarray(centre)
        return self.points[np.einsum("ij,ij->i", d, d) <= radius * radius]

    def distance(self, p) -> float:
        """The distance from `p` to the nearest point (inf for an empty map)."""
        if not len(self.keys):
            return math.inf
        d = self.points - np.asarray(p)
        return float(np.sqrt(np.einsum("ij,ij->i", d, d).min()))


def cap(apex, bearing: float, azimuth: float, elevation: float, distance: float,
        z_range: tuple[float, float]) -> np.ndarray:
    """Points about a cell apart at `distance` from `apex`, within `azimuth` of
    the horizontal `bearing` and `elevation` of the horizontal, and within
    `z_range`: where a sonar's echo may have come from (the beam gives no
    direction within it)."""
    def angles(half):
        n = max(3, int(math.ceil(2 * half * distance / VOXEL)) + 1)
        return np.linspace(-half, half, n)
    az, el = np.meshgrid(bearing + angles(azimuth), angles(elevation))
    az, el = az.ravel(), el.ravel()
    p = np.stack([apex[0] + distance * np.cos(el) * np.cos(az),
                  apex[1] + distance * np.cos(el) * np.sin(az),
                  apex[2] + distance * np.sin(el)], axis=1)
    return p[(p[:, 2] >= z_range[0]) & (p[:, 2] <= z_range[1])]
