"""The run against time: joint speeds, distance to goal and clearance, and in
dynamic mode the joints' efforts against their limits."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from mmdrake.core.robot import RATES
from mmdrake.outputs.figures.common import DPI, TIP_COLOR, figure_size, rate_label


def time_plots(result):
    """Joint speeds, distance to goal and clearance against time; in dynamic mode
    a fifth panel: each joint's applied effort over its limit."""
    built, traj = result.built, result.trajectory
    t, rates = traj["t"], traj["rates"]
    dynamic = "plant_log" in traj
    fig, axs = plt.subplots(5 if dynamic else 4, 1, figsize=figure_size("time_plots"),
                            dpi=DPI, sharex=True, layout="constrained")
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
            ax.plot(t, rates[:, RATES.index(name)], lw=1.3, label=rate_label(name))
    ax.set_ylabel("arm (rad/s)")
    ax.legend(fontsize=8, loc="upper right", ncol=5)
    ax = axs[2]
    if len(t):
        ax.plot(t, traj["goal_distance"], color=TIP_COLOR, lw=1.6)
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
    if dynamic:
        effort_panel(axs[4], built.integrator, traj)
    axs[-1].set_xlabel("time (s)")
    for ax in axs:
        ax.grid(True, color="0.9", lw=0.6)
        if len(t):
            ax.set_xlim(t[0], t[-1])
    fig.align_ylabels(axs)
    return fig


def effort_panel(ax, dynamic_robot, traj):
    """Each joint's applied effort over its effort limit (the plant's log, drawn at
    most every 10 ms), the limits at +-1."""
    t = traj["plant_t"]
    efforts = dynamic_robot.applied_efforts(traj)
    every = max(1, len(t) // 2000)
    names, limits = dynamic_robot.joint_names, dynamic_robot.effort_limits
    for i, (name, limit) in enumerate(zip(names, limits, strict=True)):
        unit = "N" if name.startswith("base_") else "N m"
        ax.plot(t[::every], efforts[::every, i] / limit, lw=1.1,
                label=f"{rate_label(name)} ({limit:.3g} {unit})")
    for y in (-1.0, 1.0):
        ax.axhline(y, color="k", ls="--", lw=0.9)
    ax.text(0.005, 0.93, "effort limits (the plant clips at them)", transform=ax.transAxes,
            fontsize=7, va="top", color="0.3")
    ax.set_ylabel("effort / limit")
    ax.set_ylim(-1.15, 1.15)
    ax.legend(fontsize=7, loc="lower right", ncol=4)
