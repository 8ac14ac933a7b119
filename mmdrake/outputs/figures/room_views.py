"""The paper's room views (figures 4-7): the room from above and from its front.

The robot is drawn at several poses along the run (earlier poses lighter) with the
base's and the end effector's paths, the obstacles and the goal. Each shape is the
orthographic projection of the model's own geometry (`geometry`), painted far to
near.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle, Polygon, Rectangle

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.outputs.figures.common import (
    BASE_PATH_COLOR,
    DEFAULT_POSES,
    DPI,
    GOAL_COLOR,
    PLAN_COLOR,
    SENSED_COLOR,
    TIP_COLOR,
    figure_size,
)
from mmdrake.outputs.figures.geometry import hull, outlines
from mmdrake.sim import config as sc

# Per view: the projected axes, the depth axis and its sign (larger is nearer).
_PROJECTIONS = {"top": ((0, 1), 2, 1.0),     # seen from above: higher is nearer
                "front": ((0, 2), 1, -1.0)}  # seen from -y: smaller y is nearer


def pose_indices(trajectory: dict, count: int = DEFAULT_POSES) -> np.ndarray:
    """`count` log rows, the first and the last included, evenly spaced along the
    end effector's path (it moves whenever any joint does, so poses spread out
    both while the base drives and while the arm preshapes with the base still)."""
    n = len(trajectory["t"])
    if n == 0:
        return np.zeros(0, dtype=int)
    tip = trajectory["tip"]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(tip, axis=0), axis=1))])
    if s[-1] <= 1e-9:
        s = np.asarray(trajectory["t"], dtype=float) - trajectory["t"][0]
    targets = np.linspace(0.0, s[-1], max(1, min(count, n)))
    return np.unique(np.searchsorted(s, targets - 1e-12).clip(0, n - 1))


def _lighten(rgba, amount: float) -> tuple:
    rgb = np.asarray(rgba[:3], dtype=float)
    return tuple(rgb + (1.0 - rgb) * amount) + (1.0,)


def _polygons(shapes, plant, context, axes: tuple[int, int], depth_axis: int,
              depth_sign: float, lighten: float, layer: float, alpha: float = 1.0):
    """Projected polygons [(depth, layer, xy, face, edge)] of outlines at one pose."""
    out = []
    for o in shapes:
        X_WB = plant.EvalBodyPoseInWorld(context, plant.get_body(o.body))
        pts = o.world_points(X_WB)
        if len(pts) < 3:
            continue
        xy = hull(pts[:, list(axes)])
        depth = depth_sign * float(np.max(pts[:, depth_axis]) if depth_sign > 0
                                   else np.min(pts[:, depth_axis]))
        face = _lighten(o.rgba, lighten)[:3] + (alpha,)
        edge = _lighten((0.1, 0.1, 0.1), 0.5 if lighten > 0 else 0.0)
        out.append((depth, layer, xy, face, edge))
    return out


def _draw_shapes(ax, built, q: np.ndarray, idx: np.ndarray, view: str) -> None:
    """The scene's shapes and the robot at the poses `idx`, painted far to near."""
    plant = built.plant
    context = plant.CreateDefaultContext()
    robot_outlines, world_outlines = outlines(built)
    axes, depth_axis, sign = _PROJECTIONS[view]
    polys = _polygons(world_outlines, plant, context, axes, depth_axis, sign, 0.0, 0,
                      alpha=0.75)
    for k, i in enumerate(idx):
        plant.SetPositions(context, q[i])
        last = k == len(idx) - 1
        lighten = 0.0 if last else 0.62 - 0.3 * k / max(1, len(idx) - 1)
        polys += _polygons(robot_outlines, plant, context, axes, depth_axis, sign,
                           lighten, k + 1)
    # Painter's order: far to near; a later pose wins a tie (it is drawn over).
    polys.sort(key=lambda p: (p[0], p[1]))
    for _, _, xy, face, edge in polys:
        ax.add_patch(Polygon(xy, closed=True, facecolor=face, edgecolor=edge,
                             linewidth=0.6, zorder=2))


def _draw_top(ax, built, xy_base: np.ndarray, tip: np.ndarray, goal: np.ndarray):
    """Seen from above: the walls, the pilot's planned motion, the paths, the goal."""
    sx, sy = built.scenario.room.size
    ax.add_patch(Rectangle((0, 0), sx, sy, fill=False, edgecolor="0.25",
                           linewidth=1.5, zorder=1))
    motion = None if built.pilot is None else built.pilot.planned_motion
    if motion is not None and len(motion.states) > 1:
        ax.plot(motion.states[:, 0], motion.states[:, 1], "-", color=PLAN_COLOR,
                lw=3.0, alpha=0.45, zorder=3, label="planned base motion")
    sensed = built.systems.get("obstacle_map")
    if sensed is not None and len(sensed.latest):
        p = sensed.latest.points
        ax.plot(p[:, 0], p[:, 1], ".", ms=2.0, color=SENSED_COLOR, zorder=3,
                label="sensed map (end)")
    ax.plot(xy_base[:, 0], xy_base[:, 1], "--", color=BASE_PATH_COLOR, lw=1.4,
            zorder=3, label="base path")
    ax.plot(tip[:, 0], tip[:, 1], "-", color=TIP_COLOR, lw=1.4, zorder=3,
            label="end-effector path")
    ax.plot(goal[0], goal[1], marker="*", ms=16, color=GOAL_COLOR, mec="k",
            mew=0.6, ls="none", zorder=4, label="goal")
    lo, hi = _extent(np.zeros(2), np.array([sx, sy]), xy_base, tip[:, :2])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_ylabel("y (m)")


MOVING_PATH_COLOR = "#c2185b"


def _draw_moving(ax, built, t: np.ndarray, idx: np.ndarray) -> None:
    """Seen from above: each moving obstacle's path over the run (its centre) and
    its footprint at the drawn poses' times (earlier ones lighter)."""
    moving = built.systems.get("moving_obstacles")
    if moving is None or not len(t):
        return
    obstacles = sc.moving_obstacles(built.scenario)
    for n, (ob, trajectory) in enumerate(zip(obstacles, moving.trajectories,
                                             strict=True)):
        centre = np.array([trajectory.position(float(s))[:2] for s in t])
        ax.plot(centre[:, 0], centre[:, 1], ":", color=MOVING_PATH_COLOR, lw=1.6,
                zorder=3, label="moving obstacle path" if n == 0 else None)
        if len(centre) > 1:
            ax.annotate("", xy=centre[-1], xytext=centre[max(0, len(centre) - 10)],
                        arrowprops=dict(arrowstyle="->", color=MOVING_PATH_COLOR),
                        zorder=3)
        for k, i in enumerate(idx):
            x, y = centre[i]
            shade = 0.0 if k == len(idx) - 1 else 0.62 - 0.3 * k / max(1, len(idx) - 1)
            face = _lighten(ob.color, shade)[:3] + (0.6,)
            shape = ob.shape
            if hasattr(shape, "radius"):
                patch = Circle((x, y), shape.radius, facecolor=face, edgecolor="0.3",
                               lw=0.6, zorder=2)
            else:
                sx, sy = shape.size[0], shape.size[1]
                patch = Rectangle((x - sx / 2, y - sy / 2), sx, sy, facecolor=face,
                                  edgecolor="0.3", lw=0.6, zorder=2)
            ax.add_patch(patch)


def _draw_front(ax, built, xy_base: np.ndarray, tip: np.ndarray, goal: np.ndarray):
    """Seen from the -y wall: the floor, the end effector's path, the goal."""
    sx, _ = built.scenario.room.size
    top = max(1.6, float(np.max(tip[:, 2])) + 0.15 if len(tip) else 1.6)
    ax.axhline(0.0, color="0.25", lw=1.5, zorder=1)
    lo, hi = _extent(np.zeros(1), np.array([sx]), xy_base[:, :1], tip[:, :1])
    ax.fill_between([lo[0], hi[0]], -0.08, 0.0, color="0.88", zorder=0)
    ax.plot(tip[:, 0], tip[:, 2], "-", color=TIP_COLOR, lw=1.4, zorder=3,
            label="end-effector path")
    ax.plot(goal[0], goal[2], marker="*", ms=16, color=GOAL_COLOR, mec="k",
            mew=0.6, ls="none", zorder=4, label="goal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(-0.08, top)
    ax.set_ylabel("z (m)")


def _label_times(ax, t: np.ndarray, idx: np.ndarray, xy_base: np.ndarray,
                 tip: np.ndarray, view: str) -> None:
    """Each pose's time, next to the base (top) or above the arm (front)."""
    for i in idx:
        if view == "top":
            # Beside the base, on the side away from the arm.
            away = xy_base[i] - tip[i, :2]
            n = float(np.linalg.norm(away))
            away = away / n if n > 1e-6 else np.array([0.0, -1.0])
            x, y = xy_base[i] + (BASE_RADIUS + 0.1) * away
        else:
            x, y = xy_base[i][0], -0.06
        ax.text(x, y, f"{t[i]:.1f} s", ha="center", va="bottom" if view == "front"
                else "center", fontsize=8, color="0.2", zorder=5, clip_on=True,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))


def _room_view(result, view: str, poses: int, title: str | None):
    built, traj = result.built, result.trajectory
    robot = built.robot
    fig = plt.figure(figsize=figure_size("top_view" if view == "top" else "front_view"),
                     dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    idx = pose_indices(traj, poses)
    q = traj["q"]
    _draw_shapes(ax, built, q, idx, view)
    xy_base = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]] if len(q) else \
        np.zeros((0, 2))
    tip = traj["tip"]
    goal = np.asarray(built.scenario.goal, dtype=float)
    (_draw_top if view == "top" else _draw_front)(ax, built, xy_base, tip, goal)
    if view == "top":
        _draw_moving(ax, built, traj["t"], idx)
    _label_times(ax, traj["t"], idx, xy_base, tip, view)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.grid(True, color="0.9", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    ax.legend(loc="best", fontsize=9, framealpha=0.9)
    status = _status_text(result.report)
    ax.set_title(title or f"{'Top' if view == 'top' else 'Front'} room view: "
                 f"{built.scenario.name} ({status})", fontsize=11)
    fig.tight_layout()
    return fig


def _extent(room_lo, room_hi, *paths, margin: float = 0.1):
    """Axis limits holding the room and, should it leave the room, the robot."""
    lo, hi = room_lo.astype(float), room_hi.astype(float)
    for p in paths:
        if len(p):
            lo = np.minimum(lo, p.min(axis=0) - BASE_RADIUS)
            hi = np.maximum(hi, p.max(axis=0) + BASE_RADIUS)
    return lo - margin, hi + margin


def _status_text(report: dict) -> str:
    if report.get("time_to_goal") is not None:
        return f"goal reached in {report['time_to_goal']:.1f} s"
    return f"{report['status']} at {report['simulated_time']:.1f} s"


def top_view(result, poses: int = DEFAULT_POSES, title: str | None = None):
    """The top room view (paper figures 4-7, upper): a matplotlib Figure."""
    return _room_view(result, "top", poses, title)


def front_view(result, poses: int = DEFAULT_POSES, title: str | None = None):
    """The front room view (paper figures 4-7, lower), seen from the -y wall."""
    return _room_view(result, "front", poses, title)
