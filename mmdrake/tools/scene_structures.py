"""The fixed structures of the confined scene families: a shelf of cubbies, a wall
with a door, and where clutter is strewn (see `mmdrake.tools.scenes`).

Every shape is an axis-aligned box (scenario obstacles have no orientation), as
plain scenario data. Each builder draws from the generator it is given, in a fixed
order, and returns the boxes, the goal (the shelf sets its height) and keep-out
rectangles in the plane where the family's random obstacles may not go (the
shelf's front, the door's passage).
"""

from __future__ import annotations

import math

import numpy as np

from mmdrake.core.robot import BASE_RADIUS

SHELF_CUBBY = (0.40, 0.40, 0.35)  # m, a cubby's inner width, depth, height
SHELF_BOARD = 0.02                # m, board thickness
SHELF_COLUMNS, SHELF_ROWS = 3, 2
SHELF_FLOOR = (0.45, 0.75)        # m, the goal cubby's floor height (the bottom row)
SHELF_GOAL_DEPTH = 0.12           # m, the goal this far inside the cubby's open front
SHELF_GOAL_RISE = (0.10, 0.20)    # m, the goal above the cubby's floor
SHELF_GOAL_SIDE = 0.08            # m, at most this far from the cubby's mid-plane
SHELF_FRONT_FREE = 0.9            # m, no random obstacle this near the shelf's front
SHELF_COLOR = [0.70, 0.58, 0.40, 1.0]

DOOR_WIDTH = (0.9, 1.2)           # m
DOOR_OFF_LINE = (0.3, 1.5)        # m, from the straight line to the door's near edge
WALL_THICKNESS, WALL_HEIGHT = 0.15, 2.0  # m
WALL_AT = (0.4, 0.6)              # fraction of the way start -> goal, along its main axis
WALL_BEYOND = 1.2                 # m, the wall runs this far past the room's sides
DOOR_FREE = 1.0                   # m, no random obstacle this near the door's passage
WALL_COLOR = [0.72, 0.72, 0.68, 1.0]

CLUTTER_AROUND = 1.0              # m, clutter fills the start-goal rectangle grown by this
CLUTTER_WALL_MARGIN = 0.3         # m, clutter centres this far inside the room


def box(name: str, centre, size, color) -> dict:
    """An axis-aligned box obstacle as scenario data (rounded to 0.1 mm)."""
    return {"name": name,
            "shape": {"__tag__": "Box", "size": [round(float(v), 4) for v in size]},
            "position": [round(float(v), 4) for v in centre], "color": list(color)}


def _shelf_frame(start, goal):
    """The shelf's front normal (toward the start, along x or y) and lateral axis."""
    d = np.asarray(start, dtype=float) - goal[:2]
    axis = int(abs(d[1]) > abs(d[0]))
    n = np.zeros(2)
    n[axis] = math.copysign(1.0, d[axis])
    return n, np.array([-n[1], n[0]])


def shelf(rng, start, goal, room: float):
    """An open shelf unit of SHELF_COLUMNS x SHELF_ROWS cubbies on a solid plinth,
    its open front toward the start, the goal SHELF_GOAL_DEPTH inside a cubby of the
    bottom row. Returns (boxes, goal, keep-out rectangles)."""
    w, dep, h = SHELF_CUBBY
    b = SHELF_BOARD
    width, depth = SHELF_COLUMNS * w + (SHELF_COLUMNS + 1) * b, dep + b
    n, t = _shelf_frame(start, goal)
    floor = float(rng.uniform(*SHELF_FLOOR))
    rise = float(rng.uniform(*SHELF_GOAL_RISE))
    side = float(rng.uniform(-SHELF_GOAL_SIDE, SHELF_GOAL_SIDE))
    mids = [-width / 2 + b + w / 2 + c * (w + b) for c in range(SHELF_COLUMNS)]
    fits = []
    for mid in mids:
        origin = goal[:2] - (mid + side) * t + SHELF_GOAL_DEPTH * n
        corners = [origin + u * t + v * n for u in (-width / 2, width / 2)
                   for v in (0.0, -depth)]
        if all(0.05 <= c[i] <= room - 0.05 for c in corners for i in (0, 1)):
            fits.append(origin)
    origin = fits[int(rng.integers(len(fits)))]
    top = floor + SHELF_ROWS * (h + b)

    def piece(name, u, v, z, size_t, size_n, size_z):
        xy = origin + u * t + v * n
        sx, sy = (size_t, size_n) if abs(t[0]) > 0.5 else (size_n, size_t)
        return box(name, (xy[0], xy[1], z), (sx, sy, size_z), SHELF_COLOR)

    boxes = [piece("shelf_plinth", 0.0, -depth / 2, floor / 2, width, depth, floor),
             piece("shelf_back", 0.0, -(dep + b / 2), (floor + top) / 2, width, b,
                   top - floor)]
    for i in range(SHELF_COLUMNS + 1):
        boxes.append(piece(f"shelf_side_{i}", -width / 2 + b / 2 + i * (w + b),
                           -dep / 2, (floor + top) / 2, b, dep, top - floor))
    for r in range(SHELF_ROWS):
        boxes.append(piece(f"shelf_board_{r}", 0.0, -dep / 2,
                           floor + r * (h + b) + h + b / 2, width, dep, b))
    goal = np.array([goal[0], goal[1], round(floor + rise, 4)])
    front = [origin + u * t + v * n for u in (-width / 2 - 0.3, width / 2 + 0.3)
             for v in (0.0, SHELF_FRONT_FREE)]
    keep_out = [_rect(front)] + [_box_rect(bx) for bx in boxes]
    return boxes, goal, keep_out


def doorway(rng, start, goal, room: float):
    """A wall across the start-goal line, across its main axis and past the room's
    sides, with one door DOOR_WIDTH wide whose near edge is DOOR_OFF_LINE from the
    straight line. Returns (boxes, goal, keep-out rectangles)."""
    s, g = np.asarray(start, dtype=float), np.asarray(goal[:2], dtype=float)
    a = int(abs(g[1] - s[1]) > abs(g[0] - s[0]))  # the main axis, the wall across it
    o = 1 - a
    span = g[a] - s[a]
    sign = math.copysign(1.0, span)
    at = s[a] + float(rng.uniform(*WALL_AT)) * span
    near_start = BASE_RADIUS + 0.2 + WALL_THICKNESS / 2
    near_goal = 0.45 + WALL_THICKNESS / 2
    at = min(max(sign * at, sign * s[a] + near_start), sign * g[a] - near_goal) * sign
    cross = s[o] + (at - s[a]) / span * (g[o] - s[o])
    width = float(rng.uniform(*DOOR_WIDTH))
    off = float(rng.uniform(*DOOR_OFF_LINE)) + width / 2
    side = 1.0 if rng.integers(2) else -1.0
    lo, hi = WALL_BEYOND + width / 2, room - WALL_BEYOND - width / 2
    for direction in (side, -side):
        centre = min(max(cross + direction * off, lo), hi)
        if abs(centre - cross) >= width / 2 + DOOR_OFF_LINE[0]:
            break
    edges = ((-WALL_BEYOND, centre - width / 2), (centre + width / 2,
                                                  room + WALL_BEYOND))
    boxes = []
    for i, (e0, e1) in enumerate(edges):
        c, size = [0.0, 0.0, WALL_HEIGHT / 2], [0.0, 0.0, WALL_HEIGHT]
        c[a], c[o] = at, (e0 + e1) / 2
        size[a], size[o] = WALL_THICKNESS, e1 - e0
        boxes.append(box(f"wall_{i}", c, size, WALL_COLOR))
    passage = np.zeros((2, 2))
    passage[a] = (at - DOOR_FREE, at + DOOR_FREE)
    passage[o] = (centre - width / 2 - 0.1, centre + width / 2 + 0.1)
    keep_out = [passage] + [_box_rect(bx) for bx in boxes]
    return boxes, np.asarray(goal, dtype=float), keep_out


def clutter_area(start, goal, room: float) -> np.ndarray:
    """Where clutter goes: the rectangle holding start and goal, grown by
    CLUTTER_AROUND and kept CLUTTER_WALL_MARGIN inside the room; [[x0, x1], [y0, y1]]."""
    pts = np.array([start[:2], goal[:2]], dtype=float)
    lo = np.maximum(pts.min(axis=0) - CLUTTER_AROUND, CLUTTER_WALL_MARGIN)
    hi = np.minimum(pts.max(axis=0) + CLUTTER_AROUND, room - CLUTTER_WALL_MARGIN)
    return np.stack([lo, hi], axis=1)


def _rect(points) -> np.ndarray:
    p = np.asarray(points)
    return np.stack([p.min(axis=0), p.max(axis=0)], axis=1)


def _box_rect(ob: dict) -> np.ndarray:
    c, size = ob["position"], ob["shape"]["size"]
    return np.array([[c[0] - size[0] / 2, c[0] + size[0] / 2],
                     [c[1] - size[1] / 2, c[1] + size[1] / 2]])


def clear_of(xy, radius: float, rects, margin: float = 0.05) -> bool:
    """Whether a disc (a footprint's bounding circle) stays `margin` clear of every
    rectangle [[x0, x1], [y0, y1]]."""
    for r in rects:
        dx = max(r[0][0] - xy[0], 0.0, xy[0] - r[0][1])
        dy = max(r[1][0] - xy[1], 0.0, xy[1] - r[1][1])
        if math.hypot(dx, dy) < radius + margin:
            return False
    return True
