"""The paper's figure 2: each rate's artificial damping against distance to goal."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from mmdrake.core.robot import RATES
from mmdrake.outputs.figures.common import DPI, figure_size, rate_label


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
    fig = plt.figure(figsize=figure_size("damping"), dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    styles = ["-", "--", "-.", ":"]
    for k, names in enumerate(groups.values()):
        f = functions[names[0]]
        ax.plot(x, [f(v) for v in x], styles[k % 4], lw=2.2,
                label=", ".join(rate_label(n) for n in names))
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
