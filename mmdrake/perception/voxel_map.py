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

import numpy as np

VOXEL = 0.08  # m: the map's cell for the sonar's echoes (one point kept in each)
CAMERA_VOXEL = 0.05  # m: the map's cell for the cameras' points
_OFFSET = 1 << 20  # cells: the keys' offset (the map spans +-52 km)


def _keys(cells: np.ndarray) -> np.ndarray:
    c = cells.astype(np.int64) + _OFFSET
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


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
        if not len(self.keys):
            return self
        v = self.points - np.asarray(apex)
        # Only the points within the cone's range (a bound a little wide, so that
        # the exact test below decides) are tested: the map's far points cost none.
        near = np.flatnonzero(np.einsum("ij,ij->i", v, v)
                              < (free_range - margin + 1e-6) ** 2)
        if not near.size:
            return self
        v = v[near]
        rho = np.hypot(v[:, 0], v[:, 1])
        az = (np.arctan2(v[:, 1], v[:, 0]) - bearing + math.pi) % (2 * math.pi) - math.pi
        el = np.arctan2(v[:, 2], rho)
        el_half = half_angle if elevation is None else elevation
        inside = ((np.abs(az) <= half_angle) & (np.abs(el) <= el_half)
                  & (np.hypot(rho, v[:, 2]) < free_range - margin)
                  & (np.hypot(rho, v[:, 2]) >= from_range))
        if not inside.any():
            return self
        keep = np.ones(len(self.keys), dtype=bool)
        keep[near[inside]] = False
        return VoxelMap(self.keys[keep], self.points[keep], self.seen)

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
