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
it (`tracking`).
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
    horizontal_reach,
)
from mmdrake.pilot import carry
from mmdrake.pilot.navigator import (
    BaseMap,
    Navigator,
    base_region,
    goal_region,
    inner_reach,
)

TIMED_MARGIN = 0.05  # m: the timed motion's clearance from the obstacles
TIMED_HEIGHT = 1.2  # m: obstacles reaching below this count (the arm carried over the base)
TIMED_SLACK = 0.05  # m: the motion ends this far inside the arm's reach (goals 0.6 m up)
TIMED_LOW_SLACK = 0.15  # m: the same for the lowest goals the arm reaches clear of the base
TIMED_RING = 0.01  # m: the slack leaves at least this much of the reach past its inner edge
TIMED_TURN_RATE = 1.0  # (fraction of STEER_RATE_LIMIT): the motion's steering rate at most
WINDOW_MARGIN = 2.0  # m: the timed motion's grid beyond the start and the goal's reach
EXACT_EXPANSIONS = 1000  # (states): the exact search's effort before the weighted one
TIMED_WEIGHT = 1.15  # (factor): the weighted search's heuristic weight
MAX_EXPANSIONS = 200000  # (states): the weighted search's effort at most
NEAR_CLEARANCE = 0.3  # m: the weighted search counts a step ending nearer than this ...
NEAR_COST = 0.05  # s: ... this much dearer (its motions keep off the obstacles)

HEURISTIC_CELLS = 400  # cells of the heuristic's cost-to-go relaxed per unit of work
MAP_CELLS = 2000  # cells of a window's clearance computed per unit of work

_GRID_DETOUR = 1.0 / math.cos(math.pi / 8)


@dataclasses.dataclass
class TimedMotion:
    """States (x, y, wheel angle) every `dt` seconds, and the commands (drive speed
    along the wheels in m/s, steering rate in rad/s) that take each state to the
    next (zeros after the last)."""

    dt: float
    states: np.ndarray
    commands: np.ndarray
    carried: bool = False  # planned on a carry.CarryMap (the arm tucked under hanging ones)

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
                     max_expansions: int = 200000, weight: float = 1.0
                     ) -> TimedMotion | None:
    """The fastest motion found from `start` (x, y, wheel angle) to a state within
    the arm's reach of the goal (`navigator.goal_region` with `slack`), keeping
    `margin` (m) of clearance, steering at most `turn_rate` x STEER_RATE_LIMIT;
    None when no motion gets there within `max_expansions` expanded states.

    Each step that turns the wheels counts `turn_cost` seconds more in the search
    (not in the motion): turning while driving costs no time in itself, and
    without it the search returns weaving motions as fast as straight ones. With
    `weight` above 1 the heuristic is weighted (weighted A*, Pohl 1970): far fewer
    states expanded, for a motion at most `weight` times the fastest found."""
    search = MotionSearch(base_map, goal, start, margin=margin, slack=slack,
                          waist_limit=waist_limit, turn_rate=turn_rate, step=step,
                          substeps=substeps, cell=cell, angle_bins=angle_bins,
                          turn_cost=turn_cost, max_expansions=max_expansions,
                          weight=weight)
    search.advance()
    return search.motion


class MotionSearch:
    """`plan_base_motion`'s search, in parts: `advance(budget)` does at most
    `budget` units of work (an expanded state, or HEURISTIC_CELLS cells of the
    heuristic's cost-to-go) and returns whether it is done; `motion` is then the
    result. Spread or not, it makes the same moves in the same order, so it ends
    with the same motion."""

    def __init__(self, base_map: BaseMap, goal, start, *, margin: float = 0.05,
                 slack: float = 0.05, waist_limit: float = math.pi,
                 turn_rate: float = 1.0, step: float = 0.2, substeps: int = 4,
                 cell: float = 0.1, angle_bins: int = 24, turn_cost: float = 0.005,
                 max_expansions: int = 200000, weight: float = 1.0,
                 near_cost: float = 0.0, navigator: Navigator | None = None,
                 base_target=None):
        v, w = DRIVE_SPEED_LIMIT, turn_rate * STEER_RATE_LIMIT
        self.weight, self.near_cost = float(weight), float(near_cost)
        self.map, self.margin, self.step, self.substeps = base_map, margin, step, substeps
        self.cell, self.angle_bins, self.turn_cost = cell, angle_bins, turn_cost
        self.max_expansions, self.dt, self.w, self.v = max_expansions, step / substeps, w, v
        # The goal's reach, or with `base_target` (x, y, radius) the cells round it.
        self.region = (goal_region(base_map, goal, slack, waist_limit)
                       if base_target is None else
                       base_region(base_map, base_target[:2], base_target[2]))
        if not self.region.any():
            self.region = goal_region(base_map, goal)
        self._navigator = navigator or Navigator(
            base_map, goal, penalty=0.0, slack=slack, waist_limit=waist_limit,
            deferred=True, target=None if base_target is None else self.region)
        self.actions = [(a * v, b * w) for a in (1.0, 0.5, 0.0, -0.5, -1.0)
                        for b in (-1.0, 0.0, 1.0) if (a, b) != (0.0, 0.0)]
        self.start = tuple(float(c) for c in start)
        self.expansions = 0  # states expanded
        self.work = 0  # units of work done
        self.done, self.motion = False, None
        self.exhausted = False  # done without a motion: none on this map
        self._queue = None

    @property
    def navigator(self) -> Navigator:
        """The heuristic's cost-to-go (penalty 0) on the map."""
        return self._navigator

    def advance(self, budget: int | None = None) -> bool:
        """Up to `budget` units of work (all that is left with None)."""
        stop = math.inf if budget is None else self.work + budget
        nav = self._navigator
        while not self.done and not nav.ready and self.work < stop:
            nav.advance(None if budget is None else HEURISTIC_CELLS)
            self.work += 1
        if not self.done and self._queue is None and self.work < stop:
            self._begin()
            self.work += 1
        if not self.done and self._queue is not None and self.work < stop:
            before = self.expansions
            self._expand(stop - self.work)
            self.work += self.expansions - before
        return self.done

    def _finish(self, motion: TimedMotion | None):
        self.done, self.motion = True, motion

    def _begin(self):
        """The start's cell, the heuristic as lists, the queue with the start."""
        base_map = self.map
        clear = base_map.clearance
        # 0 blocked, 1 free, 2 in the goal region, 3 free but nearer than NEAR_CLEARANCE
        # (dearer with `near_cost`).
        free = np.where(clear < NEAR_CLEARANCE, 3, 1) if self.near_cost else 1
        self._code = _Rows(np.where(clear > self.margin, np.where(self.region, 2, free), 0))
        heuristic = self._navigator.cost / _GRID_DETOUR / self.v
        if self.weight != 1.0:
            heuristic = heuristic * self.weight
        x0, y0, s0 = self.start
        i, j = base_map.index(x0, y0)
        if self.region[i, j]:
            return self._finish(TimedMotion(self.dt, np.array([[x0, y0, s0]]),
                                            np.zeros((1, 2))))
        if not np.isfinite(heuristic[i, j]):
            self.exhausted = True
            return self._finish(None)
        self._heuristic = _Rows(heuristic)
        # Nodes: (last state, the states on the way there, parent node, command).
        self._nodes = [((x0, y0, s0), [], -1, (0.0, 0.0))]
        self._best = {self._key(x0, y0, s0): 0.0}
        self._queue = [(heuristic[i, j], 0.0, 0)]

    def _key(self, x, y, s):
        lo, cell = self.map.lo, self.cell
        return (int((x - lo) / cell), int((y - lo) / cell),
                int((s % math.pi) / (math.pi / self.angle_bins)) % self.angle_bins)

    def _arcs(self, s: float) -> dict:
        """sin and cos of the wheel angle after each substep of a turn at +-w."""
        out = {}
        for r in (-self.w, self.w):
            for k in range(1, self.substeps + 1):
                ns = s + r * (self.dt * k)
                out[r, k] = (ns, math.sin(ns), math.cos(ns))
        return out

    def _expand(self, budget: float):
        """Expands up to `budget` states (the search's loop)."""
        base_map, code, heuristic = self.map, self._code, self._heuristic
        nodes, best, queue = self._nodes, self._best, self._queue
        lo, gcell = base_map.lo, base_map.cell
        oi, oj = base_map.offset
        ni, nj = base_map._last
        bx0, by0, bx1, by1 = base_map.bounds
        step, turn_cost, dt, key = self.step, self.turn_cost, self.dt, self._key
        near_cost = self.near_cost
        taus = [dt * k for k in range(1, self.substeps + 1)]
        while queue and self.expansions < self.max_expansions and budget > 0:
            _, t, n = heapq.heappop(queue)
            (x, y, s), _, _, _ = nodes[n]
            if best.get(key(x, y, s), math.inf) < t - 1e-12:
                continue
            self.expansions += 1
            budget -= 1
            cs, sn = math.cos(s), math.sin(s)
            arcs = None
            for u, r in self.actions:
                path = []
                for k, tau in enumerate(taus, 1):
                    if r == 0.0:
                        nx, ny, ns = x + u * tau * cs, y + u * tau * sn, s
                    else:  # an arc: the wheels turn at r while driving at u
                        if arcs is None:
                            arcs = self._arcs(s)
                        ns, sin_ns, cos_ns = arcs[r, k]
                        nx = x + u / r * (sin_ns - sn)
                        ny = y - u / r * (cos_ns - cs)
                    if not (bx0 <= nx < bx1 and by0 <= ny < by1):
                        break
                    ci = int((nx - lo) / gcell) - oi
                    cj = int((ny - lo) / gcell) - oj
                    ci = 0 if ci < 0 else ni if ci > ni else ci
                    cj = 0 if cj < 0 else nj if cj > nj else cj
                    here = (code[ci] or code.row(ci))[cj]
                    if not here:
                        break
                    path.append((nx, ny, ns))
                    if here == 2:
                        nodes.append((path[-1], tuple(path), n, (u, r)))
                        return self._finish(_unwind(nodes, len(nodes) - 1, dt))
                else:
                    nt = t + step + (turn_cost if r else 0.0) + (near_cost if here == 3
                                                                  else 0.0)
                    kk = key(nx, ny, ns)
                    if nt < best.get(kk, math.inf) - 1e-12:
                        best[kk] = nt
                        # Tuples (not lists) of floats: the collector stops tracking them.
                        nodes.append((path[-1], tuple(path), n, (u, r)))
                        h = (heuristic[ci] or heuristic.row(ci))[cj]
                        heapq.heappush(queue, (nt + h, nt, len(nodes) - 1))
        if not queue:
            self.exhausted = True
        if not queue or self.expansions >= self.max_expansions:
            self._finish(None)


class _Rows(list):
    """An array's rows as lists, each made on first use (Python reads list items
    several times faster than numpy ones; a window's rows are mostly not read)."""

    def __init__(self, array: np.ndarray):
        super().__init__([None] * len(array))
        self._array = array

    def row(self, i: int) -> list:
        self[i] = self._array[i].tolist()
        return self[i]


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
    leave it pinned against an obstacle beside the goal. At most what leaves
    TIMED_RING of the reach beyond its inner edge (`navigator.inner_reach`): for
    the lowest goals the ring of places the arm reaches from is narrow, and a
    larger slack would leave none."""
    low = (0.6 - goal_height) / (0.6 - MIN_CONTACT_FREE_GOAL_HEIGHT)
    slack = TIMED_SLACK + (TIMED_LOW_SLACK - TIMED_SLACK) * min(max(low, 0.0), 1.0)
    ring = horizontal_reach(goal_height) - inner_reach(goal_height) - TIMED_RING
    return min(slack, max(ring, 0.0))


def plan_to_reach(obstacles, room_size: float, goal, start, waist_limit: float,
                  base_target=None, carried: bool | None = None,
                  margin: float = TIMED_MARGIN) -> ReachPlan:
    """The pilot's timed motion from `start` (x, y, wheel angle) to the goal's reach
    on a room of `room_size` (m), with the TIMED_* constants: a search not yet run
    (`ReachPlan.advance`; its `motion` once done). With `base_target` (x, y, radius:
    a final pose's base) it ends within the radius of (x, y) instead. `carried`:
    on `carry.CarryMap`s (None: as `needs_carry` says, without `base_target`);
    `margin` (m): the motion's clearance."""
    if carried is None:
        carried = base_target is None and needs_carry(obstacles, room_size, goal, start,
                                                      waist_limit)
    return ReachPlan(obstacles, room_size, goal, start, waist_limit, base_target,
                     carried, margin)


def needs_carry(obstacles, room_size: float, goal, start, waist_limit: float) -> bool:
    """Whether obstacles hang above the base (`carry.hanging`) and, on the whole
    room's map of the timed motion, leave no way to the goal's reach at its margin
    (`carry.blocked`): then the timed motion is planned with the arm tucked."""
    if not carry.hanging(obstacles):
        return False
    return carry.blocked(BaseMap(obstacles, 0.0, float(room_size), top=TIMED_HEIGHT),
                         np.asarray(goal, dtype=float), start, TIMED_MARGIN,
                         timed_slack(goal[2]), waist_limit)


class ReachPlan:
    """`plan_to_reach`'s search on a window of the room: the box round the start
    and the goal's reach, WINDOW_MARGIN wider on every side. On each window the
    search is exact (weight 1) for EXACT_EXPANSIONS states, then, if not done,
    redone with the heuristic weighted by TIMED_WEIGHT (its effort then grows with
    the path, not faster), each step that ends nearer than NEAR_CLEARANCE to an
    obstacle NEAR_COST dearer (a greedier search hugs the obstacles, where the
    reactive layer slows the base and the motion stalls). While a window holds no
    motion and is smaller than the room, its margin doubles. `carried`: the
    windows are `carry.CarryMap`s (`needs_carry`). Like MotionSearch,
    `advance(budget)` (units of work, MAP_CELLS cells of a window's map one unit)
    returns whether it is done, and `motion` is then the result (or None)."""

    def __init__(self, obstacles, room_size: float, goal, start, waist_limit: float,
                 base_target=None, carried: bool = False,
                 margin: float = TIMED_MARGIN):
        self._obstacles, self._room = obstacles, float(room_size)
        self._target = base_target
        self._goal, self._start = np.asarray(goal, dtype=float), tuple(start)
        self._waist, self._slack = waist_limit, timed_slack(goal[2])
        self.margin, self.carried = WINDOW_MARGIN, bool(carried)
        self._clearance = float(margin)
        self.expansions, self.windows, self.weighted = 0, 0, False
        self.done, self.motion, self._search, self._map = False, None, None, None
        self._spent = []

    def _window(self) -> tuple[float, float, float, float]:
        reach = horizontal_reach(self._goal[2]) + self.margin
        (x, y), (gx, gy) = self._start[:2], self._goal[:2]
        return (min(x - self.margin, gx - reach), min(y - self.margin, gy - reach),
                max(x + self.margin, gx + reach), max(y + self.margin, gy + reach))

    def _new_search(self, base_map: BaseMap, weight: float, expansions: int,
                    navigator: Navigator | None = None) -> MotionSearch:
        return MotionSearch(base_map, self._goal, self._start, margin=self._clearance,
                            slack=self._slack, waist_limit=self._waist,
                            turn_rate=TIMED_TURN_RATE, weight=weight,
                            near_cost=0.0 if weight == 1.0 else NEAR_COST,
                            max_expansions=expansions, navigator=navigator,
                            base_target=self._target)

    def advance(self, budget: int | None = None) -> bool:
        left = math.inf if budget is None else budget
        while not self.done and left > 0:
            if self._search is None:
                if self._map is None:
                    self._map = (carry.CarryMap if self.carried else BaseMap)(
                        self._obstacles, 0.0, self._room, top=TIMED_HEIGHT,
                        window=self._window(), deferred=True)
                    self.windows += 1
                left -= 1
                if self._map.fill(None if budget is None else MAP_CELLS):
                    self._search = self._new_search(self._map, 1.0, EXACT_EXPANSIONS)
                    self._map = None
                continue
            search = self._search
            before = search.work
            search.advance(None if budget is None else left)
            left -= search.work - before
            if search.done:
                self._next(search)
        return self.done

    def _next(self, search: MotionSearch):
        """After a search: done, the weighted search, or a wider window. The spent
        searches are kept: freeing their many small objects at once would take a
        check's time (they go with the plan, after the run)."""
        self.expansions += search.expansions
        self._spent.append(search)
        if search.motion is None and not search.exhausted and search.weight == 1.0:
            self.weighted = True
            self._search = self._new_search(search.map, TIMED_WEIGHT, MAX_EXPANSIONS,
                                            search.navigator)
        elif search.motion is None and search.exhausted and not search.map.whole:
            self.margin *= 2.0
            self._search = None
        else:
            motion = search.motion
            if motion is not None and self.carried:
                motion = dataclasses.replace(motion, carried=True)
            self.done, self.motion, self._search = True, motion, None
