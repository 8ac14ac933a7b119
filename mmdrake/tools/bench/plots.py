"""The report's figures (matplotlib, Agg): the step cost against the obstacle count,
and top views of the suite's failed or colliding runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.outputs.files import atomic_path
from mmdrake.tools import scenes


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path, dpi: int) -> Path:
    """Writes the figure as PNG through a temporary file, then closes it."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    _pyplot().close(fig)
    return path


def plot_step_cost(rows: list[dict], path: Path) -> Path:
    """Step cost (median, 90th percentile) and floor against the obstacle count."""
    plt = _pyplot()
    us = 1e6
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    variants = list(dict.fromkeys(r.get("variant", "default") for r in rows))
    for vi, variant in enumerate(variants):
        mine = [r for r in rows if r.get("variant", "default") == variant]
        n = [r["obstacles"] for r in mine]
        tag = f" ({variant})" if len(variants) > 1 else ""
        curves = [("step", "control step", "o-")]
        if vi == 0:
            curves.append(("floor", "floor (raw Drake calls)", "s--"))
        for key, label, style in curves:
            med = [r[f"{key}_median_s"] * us for r in mine]
            p90 = [r[f"{key}_p90_s"] * us for r in mine]
            line, = ax.plot(n, med, style, label=f"{label}{tag}, median")
            ax.fill_between(n, med, p90, color=line.get_color(), alpha=0.2,
                            label=f"{label}{tag}, median to p90")
        ax.plot(n, [r["simulator_step_s"] * us for r in mine], "^:",
                label=f"simulator step{tag} (monitor, integrator)")
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xticks(n, [str(v) for v in n])
    ax.set_xlabel("obstacles in the scene")
    ax.set_ylabel("time per step (us)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Control-step cost against obstacle count")
    fig.tight_layout()
    return _save(fig, path, 120)


def _draw_obstacles(ax, obstacles: list[dict]):
    from matplotlib.patches import Circle, Rectangle

    for ob in obstacles:
        shape, (x, y, _) = ob["shape"], ob["position"]
        color = ob["color"][:3]
        if shape["__tag__"] == "Box":
            sx, sy = shape["size"][:2]
            ax.add_patch(Rectangle((x - sx / 2, y - sy / 2), sx, sy, color=color))
        else:
            floating = shape["__tag__"] == "Sphere"
            ax.add_patch(Circle((x, y), shape["radius"], color=color,
                                alpha=0.6 if floating else 1.0))


def _draw_scene(ax, outcome: dict):
    """One run's top view: obstacles, start, base path, final base and goal."""
    from matplotlib.patches import Circle

    data = scenes.scene_data(outcome["seed"], outcome["k"], outcome["family"])
    _draw_obstacles(ax, data["obstacles"])
    st = data["start"]
    ax.add_patch(Circle((st["base_x"], st["base_y"]), BASE_RADIUS, fill=False, color="k",
                        lw=0.8))
    path = np.asarray(outcome["path"]) if outcome["path"] else np.zeros((0, 2))
    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:blue", lw=1)
        ax.add_patch(Circle(tuple(path[-1]), BASE_RADIUS, fill=False, color="tab:blue",
                            lw=0.8, ls="--"))
    g = data["goal"]
    ax.plot(g[0], g[1], "*", color="tab:green", ms=9)
    pts = np.vstack([[st["base_x"], st["base_y"]], [g[0], g[1]], path.reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - 0.7, pts.max(axis=0) + 0.7
    half = max(hi - lo) / 2
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    label = outcome["failure"] or "reached"
    if outcome["collided"]:
        label += ", collision"
    ax.set_title(f"{outcome['variant']}: {outcome['family']} s{outcome['seed']} "
                 f"K={outcome['k']}\n{label}", fontsize=7)


def _failed_runs(outcomes: list[dict], limit: int) -> list[dict]:
    """Up to `limit` failed or colliding runs, round robin over the (variant, family,
    K) cells so that every cell shows."""
    groups: dict[tuple, list] = {}
    for o in outcomes:
        if o["failure"] or o["collided"]:
            groups.setdefault((o["variant"], o["family"], o["k"]), []).append(o)
    failed = []
    while len(failed) < limit and any(groups.values()):
        for runs in groups.values():
            if runs and len(failed) < limit:
                failed.append(runs.pop(0))
    return failed


def has_failures(outcomes: list[dict]) -> bool:
    """Whether `plot_failures` has a run to draw."""
    return bool(_failed_runs(outcomes, 1))


def plot_failures(outcomes: list[dict], path: Path, limit: int = 24) -> Path | None:
    """A grid of top views of failed or colliding runs; None when there are none."""
    failed = _failed_runs(outcomes, limit)
    if not failed:
        return None
    plt = _pyplot()
    cols = min(6, len(failed))
    rows = math.ceil(len(failed) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.3 * rows), squeeze=False)
    for ax, o in zip(axes.flat, failed, strict=False):
        _draw_scene(ax, o)
    for ax in list(axes.flat)[len(failed):]:
        ax.axis("off")
    fig.suptitle("Failed or colliding runs (top view): start (black), base path and "
                 "final base (blue), goal (star); spheres translucent", fontsize=9)
    fig.tight_layout()
    return _save(fig, path, 110)
