"""Figures like the paper's, drawn headless with matplotlib from the logged run.

- `top_view` and `front_view`: the room seen from above and from its front (-y),
  the robot drawn at several poses along the run (earlier poses lighter), the base's
  and the end effector's paths, the obstacles and the goal (paper figures 4-7).
  The robot is not sketched by hand: every illustration geometry of the model (the
  base, the wheels, the heading cube, each link) is placed by the plant's forward
  kinematics at the logged positions and projected orthographically, as the convex
  hull of the shape's outline, painted far to near.
- `damping_plot`: each rate's damping function against distance to goal (figure 2).
- `time_plots`: joint speeds, distance to goal and clearance against time.
- `diagram_svg`: the built system diagram, its systems and port connections, as SVG
  (through Graphviz `dot`), laid out in the order of the paper's figure 1.

matplotlib rather than a VTK render: the paper's figures are orthographic line
drawings with many poses, paths and a metric scale in one picture; with matplotlib
they are exact projections of the same geometry, sharp, labelled, deterministic and
need no GPU, EGL or display (about 0.2-0.5 s a figure).
"""

from __future__ import annotations

import html
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402
from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Role, Sphere  # noqa: E402

from mmdrake.core.robot import BASE_RADIUS, RATES  # noqa: E402
from mmdrake.outputs.files import atomic_path, write_text  # noqa: E402

DPI = 100
# Pixel sizes of each figure (width, height): tests and users can rely on them.
SIZES = {"top_view": (1000, 1000), "front_view": (1400, 560),
         "damping": (1000, 600), "time_plots": (1100, 1000)}
DEFAULT_POSES = 6
_N_CIRCLE = 32
_TIP_COLOR = "#d62728"
_BASE_PATH_COLOR = "#1f4fbf"
_PLAN_COLOR = "#8c40d9"  # the pilot's timed motion: the recording's route purple
_GOAL_COLOR = "#1a9e3f"


# ---------------------------------------------------------------- geometry

def _circle(n: int = _N_CIRCLE) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.column_stack([np.cos(a), np.sin(a)])


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2D points (Andrew's monotone chain), counter-clockwise."""
    pts = np.unique(np.round(points, 9), axis=0)
    if len(pts) < 3:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _shape_points(shape) -> tuple[np.ndarray, list[tuple[np.ndarray, float]]]:
    """Surface points (geometry frame) and spheres (centre, radius) of a shape.

    The shape's projection is the convex hull of the points' projections and of the
    spheres' projected discs: exact for boxes, cylinders, spheres and capsules.
    """
    if isinstance(shape, Box):
        s = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        return corners * s, []
    if isinstance(shape, Cylinder):
        c = _circle() * shape.radius()
        h = shape.length() / 2
        return np.vstack([np.column_stack([c, np.full(len(c), z)]) for z in (-h, h)]), []
    if isinstance(shape, Sphere):
        return np.zeros((0, 3)), [(np.zeros(3), shape.radius())]
    if isinstance(shape, Capsule):
        h = shape.length() / 2
        return np.zeros((0, 3)), [(np.array([0, 0, z]), shape.radius()) for z in (-h, h)]
    if isinstance(shape, Ellipsoid):
        a, b, c = shape.a(), shape.b(), shape.c()
        u = _circle(16)
        pts = [np.column_stack([a * u[:, 0] * np.cos(t), b * u[:, 1] * np.cos(t),
                                np.full(len(u), c * np.sin(t))])
               for t in np.linspace(-np.pi / 2, np.pi / 2, 9)]
        return np.vstack(pts), []
    # Meshes are not drawn (the model and the scenarios have none).
    return np.zeros((0, 3)), []


class _Outline:
    """One illustration geometry, ready to be placed and projected."""

    def __init__(self, gid, body, X_BG, shape, rgba, name):
        self.gid, self.body, self.X_BG, self.name = gid, body, X_BG, name
        self.points, self.spheres = _shape_points(shape)
        self.rgba = np.asarray(rgba, dtype=float)

    def world_points(self, X_WB) -> np.ndarray:
        """Points whose projection's convex hull is the outline, in the world."""
        X_WG = X_WB.multiply(self.X_BG)
        R, p = X_WG.rotation().matrix(), X_WG.translation()
        parts = [self.points @ R.T + p] if len(self.points) else []
        for centre, radius in self.spheres:
            c = R @ centre + p
            # Any projection of a sphere is its disc: circles in all three planes.
            u = _circle() * radius
            for axes in ((0, 1), (0, 2), (1, 2)):
                ring = np.tile(c, (len(u), 1))
                ring[:, axes[0]] += u[:, 0]
                ring[:, axes[1]] += u[:, 1]
                parts.append(ring)
        return np.vstack(parts) if parts else np.zeros((0, 3))


def _outlines(built) -> tuple[list[_Outline], list[_Outline]]:
    """(robot outlines, world outlines) from the plant's illustration geometry."""
    plant, inspector = built.plant, built.scene_graph.model_inspector()
    robot_bodies = set(plant.GetBodyIndices(built.robot.instance))
    robot, world = [], []
    for gid in inspector.GetAllGeometryIds(Role.kIllustration):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
        if body is None:
            continue
        props = inspector.GetIllustrationProperties(gid)
        rgba = (0.7, 0.7, 0.7, 1.0)
        if props is not None and props.HasProperty("phong", "diffuse"):
            c = props.GetProperty("phong", "diffuse")
            rgba = (c.r(), c.g(), c.b(), c.a())
        name = inspector.GetName(gid)
        outline = _Outline(gid, body.index(), inspector.GetPoseInFrame(gid),
                           inspector.GetShape(gid), rgba, name)
        if body.index() in robot_bodies:
            robot.append(outline)
        elif not name.endswith("floor"):
            world.append(outline)
    return robot, world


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


# ---------------------------------------------------------------- room views

def _lighten(rgba, amount: float) -> tuple:
    rgb = np.asarray(rgba[:3], dtype=float)
    return tuple(rgb + (1.0 - rgb) * amount) + (1.0,)


def _polygons(outlines, plant, context, axes: tuple[int, int], depth_axis: int,
              depth_sign: float, lighten: float, layer: float, alpha: float = 1.0):
    """Projected polygons [(depth, layer, xy, face, edge)] of outlines at one pose."""
    out = []
    for o in outlines:
        X_WB = plant.EvalBodyPoseInWorld(context, plant.get_body(o.body))
        pts = o.world_points(X_WB)
        if len(pts) < 3:
            continue
        xy = _hull(pts[:, list(axes)])
        depth = depth_sign * float(np.max(pts[:, depth_axis]) if depth_sign > 0
                                   else np.min(pts[:, depth_axis]))
        face = _lighten(o.rgba, lighten)[:3] + (alpha,)
        edge = _lighten((0.1, 0.1, 0.1), 0.5 if lighten > 0 else 0.0)
        out.append((depth, layer, xy, face, edge))
    return out


def _room_view(result, view: str, poses: int, title: str | None):
    built, traj = result.built, result.trajectory
    s = built.scenario
    plant, robot = built.plant, built.robot
    context = plant.CreateDefaultContext()
    robot_outlines, world_outlines = _outlines(built)
    if view == "top":
        axes, depth_axis, sign = (0, 1), 2, 1.0   # seen from above: higher is nearer
    else:
        axes, depth_axis, sign = (0, 2), 1, -1.0  # seen from -y: smaller y is nearer
    w, h = SIZES["top_view" if view == "top" else "front_view"]
    fig = plt.figure(figsize=(w / DPI, h / DPI), dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    sx, sy = s.room.size

    polys = _polygons(world_outlines, plant, context, axes, depth_axis, sign, 0.0, 0,
                      alpha=0.75)
    idx = pose_indices(traj, poses)
    q = traj["q"]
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

    xy_base = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]] if len(q) else \
        np.zeros((0, 2))
    tip = traj["tip"]
    goal = np.asarray(s.goal, dtype=float)
    if view == "top":
        ax.add_patch(Rectangle((0, 0), sx, sy, fill=False, edgecolor="0.25",
                               linewidth=1.5, zorder=1))
        motion = None if built.pilot is None else built.pilot.planned_motion
        if motion is not None and len(motion.states) > 1:
            ax.plot(motion.states[:, 0], motion.states[:, 1], "-", color=_PLAN_COLOR,
                    lw=3.0, alpha=0.45, zorder=3, label="planned base motion")
        ax.plot(xy_base[:, 0], xy_base[:, 1], "--", color=_BASE_PATH_COLOR, lw=1.4,
                zorder=3, label="base path")
        ax.plot(tip[:, 0], tip[:, 1], "-", color=_TIP_COLOR, lw=1.4, zorder=3,
                label="end-effector path")
        ax.plot(goal[0], goal[1], marker="*", ms=16, color=_GOAL_COLOR, mec="k",
                mew=0.6, ls="none", zorder=4, label="goal")
        lo, hi = _extent(np.zeros(2), np.array([sx, sy]), xy_base, tip[:, :2])
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_ylabel("y (m)")
    else:
        top = max(1.6, float(np.max(tip[:, 2])) + 0.15 if len(tip) else 1.6)
        ax.axhline(0.0, color="0.25", lw=1.5, zorder=1)
        lo, hi = _extent(np.zeros(1), np.array([sx]), xy_base[:, :1], tip[:, :1])
        ax.fill_between([lo[0], hi[0]], -0.08, 0.0, color="0.88", zorder=0)
        ax.plot(tip[:, 0], tip[:, 2], "-", color=_TIP_COLOR, lw=1.4, zorder=3,
                label="end-effector path")
        ax.plot(goal[0], goal[2], marker="*", ms=16, color=_GOAL_COLOR, mec="k",
                mew=0.6, ls="none", zorder=4, label="goal")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(-0.08, top)
        ax.set_ylabel("z (m)")
    # Each pose's time, next to the base (top) or above the arm (front).
    for i in idx:
        t = traj["t"][i]
        if view == "top":
            # Beside the base, on the side away from the arm.
            away = xy_base[i] - tip[i, :2]
            n = float(np.linalg.norm(away))
            away = away / n if n > 1e-6 else np.array([0.0, -1.0])
            x, y = xy_base[i] + (BASE_RADIUS + 0.1) * away
        else:
            x, y = xy_base[i][0], -0.06
        ax.text(x, y, f"{t:.1f} s", ha="center", va="bottom" if view == "front"
                else "center", fontsize=8, color="0.2", zorder=5, clip_on=True,
                bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.grid(True, color="0.9", lw=0.6, zorder=0)
    ax.set_axisbelow(True)
    ax.legend(loc="best", fontsize=9, framealpha=0.9)
    status = _status_text(result.report)
    ax.set_title(title or f"{'Top' if view == 'top' else 'Front'} room view: "
                 f"{s.name} ({status})", fontsize=11)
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


# ---------------------------------------------------------------- plots

def _label(name: str) -> str:
    return name.replace("_", " ")


def damping_plot(result, max_distance: float | None = None):
    """Each rate's damping c against distance to goal (paper figure 2).

    Rates with the same function share one curve and one legend entry; a dotted
    line marks where this run started.
    """
    built, traj = result.built, result.trajectory
    functions = built.damping.functions()
    d = traj["goal_distance"]
    top = max_distance or max(3.0, float(np.max(d)) * 1.05 if len(d) else 3.0)
    for f in functions.values():
        if f.distances.size:
            top = max(top, float(f.distances[-1]) * 1.2)
    x = np.linspace(0.0, top, 400)
    groups: dict[tuple, list[str]] = {}
    for name in RATES:
        f = functions[name]
        key = (tuple(f.distances.tolist()), tuple(f.values.tolist()))
        groups.setdefault(key, []).append(name)
    w, h = SIZES["damping"]
    fig = plt.figure(figsize=(w / DPI, h / DPI), dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    styles = ["-", "--", "-.", ":"]
    for k, names in enumerate(groups.values()):
        f = functions[names[0]]
        ax.plot(x, [f(v) for v in x], styles[k % 4], lw=2.2,
                label=", ".join(_label(n) for n in names))
    if len(d):
        ax.axvline(float(d[0]), color="0.45", ls=":", lw=1.2,
                   label=f"start of this run ({float(d[0]):.2f} m)")
    ax.set_xlim(0.0, top)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("distance from end effector to goal (m)")
    ax.set_ylabel("artificial damping c")
    ax.set_title(f"Artificial damping functions: {built.scenario.name}", fontsize=11)
    ax.grid(True, color="0.88", lw=0.6)
    ax.legend(fontsize=9)
    fig.tight_layout()
    return fig


def time_plots(result):
    """Joint speeds, distance to goal and clearance against time."""
    built, traj = result.built, result.trajectory
    t, rates = traj["t"], traj["rates"]
    w, h = SIZES["time_plots"]
    fig, axs = plt.subplots(4, 1, figsize=(w / DPI, h / DPI), dpi=DPI, sharex=True)
    i_drive = RATES.index("drive")
    i_steer = RATES.index("steer")
    ax = axs[0]
    if len(t):
        ax.plot(t, rates[:, i_drive], lw=1.6, label="drive (m/s)")
        ax.plot(t, rates[:, i_steer], lw=1.6, label="steer (rad/s)")
        # What the base's pseudo-force asks for with the wheels on its line: the
        # gap to |drive| is the wheels, the speed limits and the damper.
        ax.plot(t, traj["drive_speeds"][:, 0], color="0.45", lw=1.0, ls="--",
                label="speed the force asks (m/s)")
    ax.set_ylabel("base")
    ax.legend(fontsize=8, loc="upper right", ncol=2)
    ax.set_title(f"Commanded joint rates, distance to goal and clearance: "
                 f"{built.scenario.name}", fontsize=11)
    ax = axs[1]
    for name in RATES[2:]:
        if len(t):
            ax.plot(t, rates[:, RATES.index(name)], lw=1.3, label=_label(name))
    ax.set_ylabel("arm (rad/s)")
    ax.legend(fontsize=8, loc="upper right", ncol=5)
    ax = axs[2]
    if len(t):
        ax.plot(t, traj["goal_distance"], color=_TIP_COLOR, lw=1.6)
    tol = built.scenario.stop.goal_tolerance
    ax.axhline(tol, color="0.5", ls=":", lw=1.0, label=f"tolerance {tol * 1000:.0f} mm")
    ax.set_ylabel("to goal (m)")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8, loc="upper right")
    ax = axs[3]
    clearance = traj["clearance"]
    if built.obstacle_names and len(t):
        ax.plot(t, clearance, color="#8c564b", lw=1.6, label="robot to obstacles")
        a = built.scenario.controller.avoid_obstacles
        from mmdrake.sim import monitor
        coarse = getattr(monitor, "COARSE_PERIOD", None)
        if coarse:
            ax.text(0.99, 0.1, f"beyond the influence threshold the monitor samples "
                    f"clearance every {coarse:g} s", transform=ax.transAxes, fontsize=7,
                    ha="right", va="bottom", color="0.4")
        ax.axhline(a.influence, color="0.5", ls="--", lw=1.0,
                   label=f"influence {a.influence:.2f} m")
        ax.axhline(a.margin, color="0.5", ls=":", lw=1.0,
                   label=f"safety margin {a.margin:.2f} m")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.legend(fontsize=8, loc="upper right")
        ax.set_ylim(bottom=min(0.0, float(np.min(clearance)) - 0.05))
    else:
        ax.text(0.5, 0.5, "no obstacles", transform=ax.transAxes, ha="center",
                va="center", color="0.4")
        ax.set_yticks([])
    ax.set_ylabel("clearance (m)")
    ax.set_xlabel("time (s)")
    for ax in axs:
        ax.grid(True, color="0.9", lw=0.6)
        if len(t):
            ax.set_xlim(t[0], t[-1])
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------- saving

def render_png(fig, path: str | Path) -> Path:
    """Writes a Figure as PNG to `path` (as is: callers choose atomicity) and closes it."""
    try:
        fig.savefig(path, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    return Path(path)


def save_png(fig, path: str | Path) -> Path:
    """Saves a Figure as PNG atomically (temp file, then rename) and closes it."""
    try:
        with atomic_path(path) as tmp:
            render_png(fig, tmp)
    finally:
        plt.close(fig)
    return Path(path)


FIGURES = {"top_view": top_view, "front_view": front_view,
           "damping": damping_plot, "time_plots": time_plots}


def make_figure(name: str, result, poses: int = DEFAULT_POSES):
    """One of FIGURES by name, as a matplotlib Figure."""
    make = FIGURES[name]
    return make(result, poses) if name in ("top_view", "front_view") else make(result)


def save_figures(result, folder: str | Path, poses: int = DEFAULT_POSES) -> dict:
    """Writes every PNG figure into `folder`, each atomically; returns {name: path}."""
    folder = Path(folder)
    return {name: save_png(make_figure(name, result, poses), folder / f"{name}.png")
            for name in FIGURES}


# ---------------------------------------------------------------- diagram

_ORDER = ("integrator", "position_to_pose", "scene_graph", "move_to_goal",
          "avoid_static_obstacle", "artificial_damping", "move_robot", "run_monitor")
_FILL = {"integrator": "#fde7c8", "position_to_pose": "#e4e4e4", "scene_graph": "#e4e4e4",
         "move_to_goal": "#d6ecd2", "avoid_static_obstacle": "#d6ecd2",
         "artificial_damping": "#dde6f6", "move_robot": "#f9d7d7", "run_monitor": "#efefef"}


def _node_label(system) -> str:
    """An HTML-like Graphviz label: name, class, inputs on the left, outputs right."""
    name = html.escape(system.get_name())
    cls = html.escape(type(system).__name__)
    ins = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    outs = [system.get_output_port(i).get_name()
            for i in range(system.num_output_ports())]
    rows = max(len(ins), len(outs), 1)
    cells = []
    for r in range(rows):
        left = (f'<td port="i{r}" align="left">{html.escape(ins[r])}</td>'
                if r < len(ins) else '<td border="0"></td>')
        right = (f'<td port="o{r}" align="right">{html.escape(outs[r])}</td>'
                 if r < len(outs) else '<td border="0"></td>')
        cells.append(f"<tr>{left}{right}</tr>")
    return (f'<<table border="0" cellborder="1" cellspacing="0" cellpadding="3">'
            f'<tr><td colspan="2" border="0"><b>{name}</b><br/>'
            f'<font point-size="9">{cls}</font></td></tr>{"".join(cells)}</table>>')


def diagram_dot(built) -> str:
    """Graphviz source of the built diagram: every system, every port connection.

    Read from the Diagram itself (`GetSystems`, `connection_map`), so it shows the
    wiring as built; the layout follows figure 1 (state -> schemas -> MoveRobot ->
    integrator), with the feedback edge drawn back.
    """
    diagram = built.diagram
    systems = list(diagram.GetSystems())
    ids = {id(s): f"s{k}" for k, s in enumerate(systems)}
    rank = {n: k for k, n in enumerate(_ORDER)}
    lines = [f'digraph "{diagram.get_name()}" {{',
             '  rankdir=LR; nodesep=0.25; ranksep=0.6; newrank=true;',
             '  node [shape=plaintext, fontname="Helvetica", fontsize=11];',
             '  edge [fontname="Helvetica", fontsize=8, color="#555555", arrowsize=0.7];',
             f'  label=<<b>{html.escape(diagram.get_name())}</b>: the diagram as wired by '
             f'mmdrake.sim.builder.build_diagram<br/><font point-size="10">red: the '
             f'feedback edge (rates into the integrator); the MultibodyPlant is the '
             f'kinematic model inside position_to_pose</font>>; labelloc=t; '
             f'fontname="Helvetica"; fontsize=13;']
    schema_ids = {id(s) for s in built.schemas}
    lines.append('  subgraph cluster_schemas { label="motor schemas"; '
                 'style="rounded,dashed"; color="#4a8a3f"; fontsize=10;')
    for s in systems:
        if id(s) in schema_ids:
            lines.append(f'    {ids[id(s)]} [label={_node_label(s)}];')
    lines.append("  }")
    for s in systems:
        if id(s) in schema_ids:
            continue
        fill = _FILL.get(s.get_name(), "#f4f0ff")
        lines.append(f'  {ids[id(s)]} [label={_node_label(s)}, style=filled, '
                     f'fillcolor="{fill}"];')
    for (dst, in_index), (src, out_index) in diagram.connection_map().items():
        back = rank.get(src.get_name(), 0) > rank.get(dst.get_name(), 99)
        attrs = ' [constraint=false, color="#b03030", penwidth=1.4]' if back else ""
        lines.append(f'  {ids[id(src)]}:o{int(out_index)}:e -> '
                     f'{ids[id(dst)]}:i{int(in_index)}:w{attrs};')
    lines.append("}")
    return "\n".join(lines) + "\n"


def dot_available() -> bool:
    return shutil.which("dot") is not None


def diagram_svg(built) -> str:
    """The diagram as SVG text (needs Graphviz's `dot`: Debian package graphviz)."""
    if not dot_available():
        raise RuntimeError("Graphviz 'dot' is not installed (Debian package graphviz; "
                           "scripts/setup-system.sh run installs it)")
    proc = subprocess.run(["dot", "-Tsvg"], input=diagram_dot(built), text=True,
                          capture_output=True, check=False, timeout=60)
    if proc.returncode != 0:
        raise RuntimeError(f"dot failed: {proc.stderr.strip().splitlines()[:1]}")
    return proc.stdout


def save_diagram_svg(built, path: str | Path) -> Path:
    """Writes the diagram SVG atomically."""
    return write_text(path, diagram_svg(built))
