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

The pilot plans one before the start (`plan_to_reach`) and drives the base along
it: `nearest_state` finds where the base is on it, `track_command` gives the
steering rate and drive speed there.
"""

from __future__ import annotations

import dataclasses
import heapq
import math

import numpy as np

from mmdrake.core.robot import (
    DRIVE_SPEED_LIMIT,
    MIN_CONTACT_FREE_GOAL_HEIGHT,
    STEER_RATE_LIMIT,
    fold_line_angle,
)
from mmdrake.pilot.navigator import BaseMap, Navigator, goal_region

TIMED_MARGIN = 0.05  # m: the timed motion's clearance from the obstacles
TIMED_HEIGHT = 1.2  # m: obstacles reaching below this count (the arm carried over the base)
TIMED_SLACK = 0.05  # m: the motion ends this far inside the arm's reach (goals 0.6 m up)
TIMED_LOW_SLACK = 0.15  # m: the same for the lowest goals the arm reaches clear of the base
TIMED_TURN_RATE = 1.0  # (fraction of STEER_RATE_LIMIT): the motion's steering rate at most

_GRID_DETOUR = 1.0 / math.cos(math.pi / 8)
_TRACK_STEER_GAIN = 5.0  # 1/s: the wheels onto the timed motion's wheel angle
_TRACK_OFFSET_GAIN = 2.0  # 1/m: the base back onto the timed motion's line
_TRACK_WINDOW = 40  # states (2 s): how far on the base is looked for along the motion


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


def timed_slack(goal_height: float) -> float:
    """How far inside the arm's reach the timed motion ends (m): TIMED_SLACK for
    goals 0.6 m high and up, rising linearly to TIMED_LOW_SLACK at the lowest
    height the arm reaches clear of the base. Near it the arm reaches the goal only
    steeply down, in few poses, and a base stopped at the edge of the reach can
    leave it pinned against an obstacle beside the goal."""
    low = (0.6 - goal_height) / (0.6 - MIN_CONTACT_FREE_GOAL_HEIGHT)
    return TIMED_SLACK + (TIMED_LOW_SLACK - TIMED_SLACK) * min(max(low, 0.0), 1.0)


def plan_to_reach(obstacles, room_size: float, goal, start, waist_limit: float
                  ) -> TimedMotion | None:
    """The pilot's timed motion from `start` (x, y, wheel angle) to the goal's reach
    on a room of `room_size` (m), with the TIMED_* constants."""
    return plan_base_motion(
        BaseMap(obstacles, 0.0, room_size, top=TIMED_HEIGHT), goal, start,
        margin=TIMED_MARGIN, slack=timed_slack(goal[2]), waist_limit=waist_limit,
        turn_rate=TIMED_TURN_RATE)


def nearest_state(motion: TimedMotion, start: int, x: float, y: float,
                  steer: float | None = None) -> int:
    """The motion's state nearest the base at (x, y), searched over the 2 s from
    state `start` on (the last one found); with `steer`, wheel angles count too
    (0.2 m per rad), so the search moves on while the base turns its wheels in
    place."""
    window = motion.states[start:start + _TRACK_WINDOW]
    d = np.hypot(window[:, 0] - x, window[:, 1] - y)
    if steer is not None:
        d = d + 0.2 * np.abs(fold_line_angle(window[:, 2] - steer))
    return start + int(np.argmin(d))


def track_command(motion: TimedMotion, i: int, x: float, y: float,
                  steer: float) -> tuple[float, float]:
    """(steering rate, drive speed) for a base at (x, y) with wheel angle `steer`
    at the motion's state i: its commands there, with feedback that turns the
    wheels onto the motion's wheel angle one state on (_TRACK_STEER_GAIN) and,
    through it, the base back onto the motion's line (atan of _TRACK_OFFSET_GAIN
    times the offset); the drive slows by the cosine of the wheels' error."""
    states, commands = motion.states, motion.commands
    j = min(i + 1, len(states) - 1)
    u, r = commands[i]
    heading = states[j, 2] if u >= 0 else states[j, 2] + math.pi
    ex, ey = x - states[i, 0], y - states[i, 1]
    left = -math.sin(heading) * ex + math.cos(heading) * ey
    error = fold_line_angle(states[j, 2] - math.atan(_TRACK_OFFSET_GAIN * left) - steer)
    return r + _TRACK_STEER_GAIN * error, u * max(math.cos(error), 0.0)
