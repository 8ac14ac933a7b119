"""Driving the base along a timed motion (`motion_plan`): where the base is on it
(`nearest_state`) and the steering rate and drive speed there (`track_command`)."""

from __future__ import annotations

import math

import numpy as np

from mmdrake.core.robot import fold_line_angle
from mmdrake.pilot.motion_plan import TimedMotion

_TRACK_STEER_GAIN = 5.0  # 1/s: the wheels onto the timed motion's wheel angle
_TRACK_OFFSET_GAIN = 2.0  # 1/m: the base back onto the timed motion's line
_TRACK_WINDOW = 40  # states (2 s): how far on the base is looked for along the motion


def nearest_state(motion: TimedMotion, start: int, x: float, y: float,
                  steer: float | None = None) -> int:
    """The motion's state nearest the base at (x, y), searched over the 2 s from
    state `start` on (the last one found); with `steer`, wheel angles count too
    (0.2 m per rad), so the search moves on while the base turns its wheels in
    place."""
    window = motion.states[start:start + _TRACK_WINDOW]
    d = np.hypot(window[:, 0] - x, window[:, 1] - y)
    if steer is not None:
        d = d + 0.2 * np.abs(fold_line_angle(window[:, 2] - steer))
    return start + int(np.argmin(d))


def track_command(motion: TimedMotion, i: int, x: float, y: float,
                  steer: float) -> tuple[float, float]:
    """(steering rate, drive speed) for a base at (x, y) with wheel angle `steer`
    at the motion's state i: its commands there, with feedback that turns the
    wheels onto the motion's wheel angle one state on (_TRACK_STEER_GAIN) and,
    through it, the base back onto the motion's line (atan of _TRACK_OFFSET_GAIN
    times the offset); the drive slows by the cosine of the wheels' error."""
    states, commands = motion.states, motion.commands
    j = min(i + 1, len(states) - 1)
    u, r = commands[i]
    heading = states[j, 2] if u >= 0 else states[j, 2] + math.pi
    ex, ey = x - states[i, 0], y - states[i, 1]
    left = -math.sin(heading) * ex + math.cos(heading) * ey
    error = fold_line_angle(states[j, 2] - math.atan(_TRACK_OFFSET_GAIN * left) - steer)
    return r + _TRACK_STEER_GAIN * error, u * max(math.cos(error), 0.0)

