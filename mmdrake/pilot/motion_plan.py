"""A timed motion for the synchro-drive base (beyond the paper: the pilot plans
the base's way with the base's own limits, paper section 6).

The navigator's grid routes keep to the middle of passages but ignore how the base
moves: it drives along its wheels, either way, at most DRIVE_SPEED_LIMIT, and steers
them at most STEER_RATE_LIMIT, so a corner costs its angle over the steering rate
unless the base turns on a wide arc. `plan_base_motion` searches those motions
(hybrid A*, Dolgov et al. 2008): from each state (x, y, wheel angle) the base drives
for `step` seconds at full, half or no speed, either way, with the wheels turning
at the limit either way or held, keeping `margin` of clearance on the base map.
States are pruned by cell and wheel-angle bin; the heuristic, the grid's shortest
route to the goal region at top speed over the 8-connected grid's worst detour,
never overestimates. The result is a motion the base can drive exactly: its
commands, integrated, give its states.
"""

from __future__ import annotations

import dataclasses
import heapq
import math

import numpy as np

from mmdrake.core.robot import DRIVE_SPEED_LIMIT, STEER_RATE_LIMIT
from mmdrake.pilot.navigator import BaseMap, Navigator, goal_region

_GRID_DETOUR = 1.0 / math.cos(math.pi / 8)


@dataclasses.dataclass
class TimedMotion:
    """States (x, y, wheel angle) every `dt` seconds, and the commands (drive speed
    along the wheels in m/s, steering rate in rad/s) that take each state to the
    next (zeros after the last)."""

    dt: float
    states: np.ndarray
    commands: np.ndarray

    @property
    def duration(self) -> float:
        return self.dt * (len(self.states) - 1)

    @property
    def arc(self) -> np.ndarray:
        """The distance driven up to each state (m)."""
        steps = np.hypot(*np.diff(self.states[:, :2], axis=0).T)
        return np.concatenate(([0.0], np.cumsum(steps)))


def plan_base_motion(base_map: BaseMap, goal, start, *, margin: float = 0.05,
                     slack: float = 0.05, waist_limit: float = math.pi,
                     turn_rate: float = 1.0, step: float = 0.2, substeps: int = 4,
                     cell: float = 0.1, angle_bins: int = 24, turn_cost: float = 0.005,
                     max_expansions: int = 200000) -> TimedMotion | None:
    """The fastest motion found from `start` (x, y, wheel angle) to a state within
    the arm's reach of the goal (`navigator.goal_region` with `slack`), keeping
    `margin` (m) of clearance, steering at most `turn_rate` x STEER_RATE_LIMIT;
    None when no motion gets there within `max_expansions` expanded states.

    Each step that turns the wheels counts `turn_cost` seconds more in the search
    (not in the motion): turning while driving costs no time in itself, and
    without it the search returns weaving motions as fast as straight ones."""
    v, w = DRIVE_SPEED_LIMIT, turn_rate * STEER_RATE_LIMIT
    region = goal_region(base_map, goal, slack, waist_limit)
    if not region.any():
        region = goal_region(base_map, goal)
    heuristic = Navigator(base_map, goal, penalty=0.0, slack=slack,
                          waist_limit=waist_limit).cost / _GRID_DETOUR / v
    clear = base_map.clearance
    lo = base_map.lo
    hi = lo + base_map.cell * len(base_map.axis)
    actions = [(a * v, b * w) for a in (1.0, 0.5, 0.0, -0.5, -1.0) for b in (-1.0, 0.0, 1.0)
               if (a, b) != (0.0, 0.0)]
    bin_width = math.pi / angle_bins
    dt = step / substeps

    def key(x, y, s):
        return (int((x - lo) / cell), int((y - lo) / cell),
                int((s % math.pi) / bin_width) % angle_bins)

    x0, y0, s0 = (float(c) for c in start)
    i, j = base_map.index(x0, y0)
    if region[i, j]:
        return TimedMotion(dt, np.array([[x0, y0, s0]]), np.zeros((1, 2)))
    if not np.isfinite(heuristic[i, j]):
        return None
    # Nodes: (last state, the states on the way there, parent node, command).
    nodes = [((x0, y0, s0), [], -1, (0.0, 0.0))]
    best = {key(x0, y0, s0): 0.0}
    queue = [(heuristic[i, j], 0.0, 0)]
    expansions = 0
    while queue and expansions < max_expansions:
        _, t, n = heapq.heappop(queue)
        (x, y, s), _, _, _ = nodes[n]
        if best.get(key(x, y, s), math.inf) < t - 1e-12:
            continue
        expansions += 1
        for u, r in actions:
            path = []
            for k in range(1, substeps + 1):
                tau = dt * k
                if r == 0.0:
                    nx, ny, ns = x + u * tau * math.cos(s), y + u * tau * math.sin(s), s
                else:  # an arc: the wheels turn at r while driving at u
                    ns = s + r * tau
                    nx = x + u / r * (math.sin(ns) - math.sin(s))
                    ny = y - u / r * (math.cos(ns) - math.cos(s))
                if not (lo <= nx < hi and lo <= ny < hi):
                    break
                ci, cj = base_map.index(nx, ny)
                if not clear[ci, cj] > margin:
                    break
                path.append((nx, ny, ns))
                if region[ci, cj]:
                    nodes.append((path[-1], path, n, (u, r)))
                    return _unwind(nodes, len(nodes) - 1, dt)
            else:
                nt = t + step + (turn_cost if r else 0.0)
                kk = key(nx, ny, ns)
                if nt < best.get(kk, math.inf) - 1e-12:
                    best[kk] = nt
                    nodes.append((path[-1], path, n, (u, r)))
                    heapq.heappush(queue, (nt + heuristic[ci, cj], nt, len(nodes) - 1))
    return None


def _unwind(nodes, n: int, dt: float) -> TimedMotion:
    """The motion from the start to node n, one state per substep."""
    chunks = []
    while n > 0:
        _, path, parent, command = nodes[n]
        chunks.append((path, command))
        n = parent
    chunks.reverse()
    states = [nodes[0][0]] + [p for path, _ in chunks for p in path]
    commands = [c for path, c in chunks for _ in path] + [(0.0, 0.0)]
    return TimedMotion(dt, np.array(states), np.array(commands))
