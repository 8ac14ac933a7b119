"""A planned way in joint space to a final pose (beyond the paper; paper 6: the
planner configures the reactive layer; the issue's "if a straight joint-space
approach is blocked, plan one").

Where the straight way from the arm's carry pose to a collision-free final pose
(`feasibility.ReachProblem.unfolds`) passes through an obstacle, `plan_path`
searches one, before the run: a seeded bidirectional rapidly-exploring random
tree (RRT-Connect, Kuffner and LaValle 2000) over the base's place and the four
arm joints that bend (the wrist's twist and the wheels' angle held), each pose on
its edges checked clear by SceneGraph's signed distances, the joints within
their limits less the joint-limit schema's margin; then shortened (each
waypoint joined straight to the farthest later one it sees), each piece made
into moves of the base alone and of the arm alone (the pilot drives the base
and pulls the arm apart: their moves at once would not keep to the checked
line), and cut into waypoints at most VIA_STEP apart, which the pilot hands out
one after the other (`final_pose`). The work is counted in poses checked
(`budget`): bounded, and the same scene gives the same path.
"""

from __future__ import annotations

import math

import numpy as np

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.extensions.joint_limits import MARGIN as LIMIT_MARGIN

PATH_BUDGET = 20000  # (poses checked): the search's and the shortening's work, at most
PATH_STEP = 0.25  # rad: the trees' step (a metre of the base counts BASE_WEIGHT rad)
CHECK_STEP = 0.03  # rad: the poses checked along an edge, this far apart at most
BASE_WEIGHT = 2.0  # rad per m: the base's moves against the joints' in the metric
BASE_BOX = 0.3  # m: the base kept within this of the box of its start and its end
GOAL_BIAS = 0.1  # (fraction): the trees' samples taken at the other tree's root
VIA_STEP = 0.2  # rad: the path's waypoints this far apart at most
SPLIT_DEPTH = 4  # (count): halvings of a piece moving base and arm at once, at most
_JOINTS = ("waist", "shoulder", "elbow", "wrist_tilt")


class _Checker:
    """Poses (the path's coordinates) checked clear, counted against a budget."""

    def __init__(self, problem, template, clearance: float, budget: int):
        self.problem, self.clearance, self.left = problem, clearance, int(budget)
        idx = problem.robot.q_index
        self.template = np.array(template, dtype=float)
        self.slots = [idx["base_x"], idx["base_y"]] + [idx[n] for n in _JOINTS]
        self.scale = np.array([BASE_WEIGHT, BASE_WEIGHT] + [1.0] * len(_JOINTS))
        query = problem.scene_graph.get_query_output_port()
        self._query = lambda: query.Eval(problem._sg_context)

    def q(self, c) -> np.ndarray:
        out = self.template.copy()
        out[self.slots] = np.asarray(c) / self.scale
        return out

    def coords(self, q) -> np.ndarray:
        return np.asarray(q, dtype=float)[self.slots] * self.scale

    def clear(self, c) -> bool:
        """Whether pose c is clear by the clearance (one unit of the budget)."""
        self.left -= 1
        p = self.problem
        p.plant.SetPositions(p.plant_context, self.q(c))
        pairs = self._query().ComputeSignedDistancePairwiseClosestPoints(
            self.clearance + 0.01)
        return all(pair.distance >= self.clearance for pair in pairs)

    def edge(self, a, b) -> bool:
        """Whether the straight way from a (clear) to b is clear, CHECK_STEP apart;
        False, too, once the budget is spent."""
        n = max(int(math.ceil(np.linalg.norm(b - a) / CHECK_STEP)), 1)
        for k in range(1, n + 1):
            if self.left <= 0 or not self.clear(a + (b - a) * (k / n)):
                return False
        return True


class _Tree:
    def __init__(self, root, capacity: int):
        self.nodes = np.empty((capacity, len(root)))
        self.nodes[0] = root
        self.parent = [-1]

    def __len__(self):
        return len(self.parent)

    def nearest(self, c) -> int:
        d = np.sum((self.nodes[:len(self)] - c) ** 2, axis=1)
        return int(np.argmin(d))

    def add(self, c, parent: int) -> int:
        self.nodes[len(self)] = c
        self.parent.append(parent)
        return len(self) - 1

    def branch(self, i: int) -> list:
        out = []
        while i >= 0:
            out.append(self.nodes[i].copy())
            i = self.parent[i]
        return out


def _extend(tree: _Tree, target, check: _Checker) -> tuple[int, bool]:
    """One PATH_STEP from the tree's node nearest `target` toward it: the new node
    (or -1, blocked) and whether it is the target."""
    i = tree.nearest(target)
    near = tree.nodes[i]
    gap = float(np.linalg.norm(target - near))
    reached = gap <= PATH_STEP
    new = target if reached else near + (target - near) * (PATH_STEP / gap)
    if not check.edge(near, new):
        return -1, False
    return tree.add(new, i), reached


def _connect(tree: _Tree, target, check: _Checker) -> int:
    """Steps from `tree` toward `target` until it is reached (its node) or blocked
    (-1)."""
    while check.left > 0:
        i, reached = _extend(tree, target, check)
        if i < 0 or reached:
            return i if reached else -1
    return -1


def _bounds(check: _Checker, a, b, room) -> tuple[np.ndarray, np.ndarray]:
    robot = check.problem.robot
    joints = [robot.q_index[n] for n in _JOINTS]
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    lo[:2] = np.maximum(lo[:2] - BASE_BOX * BASE_WEIGHT, BASE_RADIUS * BASE_WEIGHT)
    hi[:2] = np.minimum(hi[:2] + BASE_BOX * BASE_WEIGHT,
                        (np.asarray(room) - BASE_RADIUS) * BASE_WEIGHT)
    lo[2:] = np.minimum(robot.q_lower[joints] + LIMIT_MARGIN, lo[2:])
    hi[2:] = np.maximum(robot.q_upper[joints] - LIMIT_MARGIN, hi[2:])
    return lo, hi


def _search(check: _Checker, a, b, room, seed: int) -> list | None:
    """RRT-Connect from a to b: the waypoints from a to b, or None."""
    rng = np.random.default_rng(seed)
    lo, hi = _bounds(check, a, b, room)
    trees = [_Tree(a, check.left + 2), _Tree(b, check.left + 2)]
    flipped = False  # trees[0] grows from b
    while check.left > 0:
        grow, other = trees
        sample = (other.nodes[0] if rng.random() < GOAL_BIAS
                  else lo + (hi - lo) * rng.random(len(a)))
        i, _ = _extend(grow, sample, check)
        if i >= 0:
            j = _connect(other, grow.nodes[i], check)
            if j >= 0:
                ways = [grow.branch(i), other.branch(j)]
                if flipped:
                    ways.reverse()
                return ways[0][::-1] + ways[1][1:]
        trees.reverse()
        flipped = not flipped
    return None


def _shorten(check: _Checker, way: list) -> list:
    """Each waypoint joined straight to the farthest later one it sees."""
    out, i = [way[0]], 0
    while i < len(way) - 1:
        j = len(way) - 1
        while j > i + 1 and not check.edge(way[i], way[j]):
            j -= 1
        out.append(way[j])
        i = j
    return out


def _split(check: _Checker, a, b, depth: int = SPLIT_DEPTH) -> list | None:
    """The waypoints after a to b of a way that moves the base or the arm, never
    both at once (the pilot drives them apart): the base first or the arm first,
    whichever is clear, else each half of the way so; None past `depth` halvings."""
    if not np.any(a[:2] != b[:2]) or not np.any(a[2:] != b[2:]):
        return [b]
    for corner in (np.concatenate([b[:2], a[2:]]), np.concatenate([a[:2], b[2:]])):
        if check.edge(a, corner) and check.edge(corner, b):
            return [corner, b]
    if depth == 0 or check.left <= 0:
        return None
    middle = (a + b) / 2
    first = _split(check, a, middle, depth - 1)
    second = None if first is None else _split(check, middle, b, depth - 1)
    return None if second is None else first + second


def _cut(way: list) -> list:
    out = [way[0]]
    for a, b in zip(way[:-1], way[1:], strict=True):
        n = max(int(math.ceil(np.linalg.norm(b - a) / VIA_STEP)), 1)
        out += [a + (b - a) * (k / n) for k in range(1, n + 1)]
    return out


def plan_path(problem, start, goal, clearance: float, *, budget: int = PATH_BUDGET,
              seed: int = 0) -> np.ndarray | None:
    """A way from positions `start` to positions `goal` (both clear; the wrist's
    twist and the wheels' angle are goal's throughout), every pose on its straight
    pieces clear by `clearance` (m) on `problem` (a feasibility.ReachProblem): an
    array of positions, a row per waypoint, the first start's, the last goal's;
    None when `budget` poses checked found none."""
    check = _Checker(problem, goal, clearance, budget)
    a, b = check.coords(start), check.coords(goal)
    if not (check.clear(a) and check.clear(b)):
        return None
    way = [a, b] if check.edge(a, b) else _search(check, a, b, problem.room, seed)
    if way is None:
        return None
    way = _shorten(check, way)
    apart = [way[0]]
    for a, b in zip(way[:-1], way[1:], strict=True):
        pieces = _split(check, a, b)
        if pieces is None:
            return None
        apart += pieces
    return np.array([check.q(c) for c in _cut(apart)])
