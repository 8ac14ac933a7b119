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

Modules: `room_views`, `damping_plot`, `time_plots`, `diagram`; `geometry` projects
the model's shapes, `common` holds the sizes and colours.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from mmdrake.outputs.figures.common import DEFAULT_POSES, DPI, SIZES  # noqa: E402
from mmdrake.outputs.figures.damping_plot import damping_plot  # noqa: E402
from mmdrake.outputs.figures.diagram import (  # noqa: E402
    diagram_dot,
    diagram_svg,
    dot_available,
    save_diagram_svg,
)
from mmdrake.outputs.figures.room_views import (  # noqa: E402
    front_view,
    pose_indices,
    top_view,
)
from mmdrake.outputs.figures.time_plots import time_plots  # noqa: E402
from mmdrake.outputs.files import atomic_path  # noqa: E402

__all__ = [
    "DEFAULT_POSES", "DPI", "FIGURES", "SIZES", "damping_plot", "diagram_dot",
    "diagram_svg", "dot_available", "front_view", "make_figure", "pose_indices",
    "render_png", "save_diagram_svg", "save_figures", "save_png", "time_plots",
    "top_view",
]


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
