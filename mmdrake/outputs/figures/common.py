"""What the figures share: pixel sizes, resolution, colours and small helpers."""

from __future__ import annotations

DPI = 100
# Pixel sizes of each figure (width, height): tests and users can rely on them.
SIZES = {"top_view": (1000, 1000), "front_view": (1400, 560),
         "damping": (1000, 600), "time_plots": (1100, 1000)}
DEFAULT_POSES = 6
TIP_COLOR = "#d62728"
BASE_PATH_COLOR = "#1f4fbf"
PLAN_COLOR = "#8c40d9"  # the pilot's timed motion: the recording's route purple
SENSED_COLOR = "#f23399"  # the sensed map's points: the recording's pink
GOAL_COLOR = "#1a9e3f"


def figure_size(name: str) -> tuple[float, float]:
    """The figsize (inches) giving figure `name` its SIZES in pixels at DPI."""
    w, h = SIZES[name]
    return w / DPI, h / DPI


def rate_label(name: str) -> str:
    """A rate's name as a legend label (wrist_tilt -> wrist tilt)."""
    return name.replace("_", " ")
