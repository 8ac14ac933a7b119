"""The pilot's choice of damping functions before the run (paper section 6: "the
planner will select the type of damping functions to be used as well as their
parameterization")."""

from __future__ import annotations

from mmdrake.core.damping import PiecewiseLinear


def fast_damping() -> dict[str, PiecewiseLinear]:
    """Damping for speed: steer 0.5, drive 0.4; arm joints 0.3 within 1.5 m of the
    goal, rising to 0.6 at 2.5 m and beyond.

    With the unit goal pull the drive's pseudo-force gives 2.5 m/s, so the base
    runs at its top speed, and near the goal the arm joints move three times
    faster than with unit damping, finishing their reach while the base travels.
    Far from it they move at half that (figure 2's shape, paper 4.4: arm damping
    falls as the goal nears, so the arm preshapes as the base arrives), which keeps
    an arm from reaching out across the obstacles a planned motion carries the
    base past (see the README's measurements).
    """
    arm = PiecewiseLinear([1.5, 2.5], [0.3, 0.6])
    return {"steer": PiecewiseLinear([], [0.5]), "drive": PiecewiseLinear([], [0.4]),
            "waist": arm, "shoulder": arm, "elbow": arm, "wrist_tilt": arm,
            "wrist_twist": arm}


def choose_damping(given: dict[str, PiecewiseLinear] | None
                   ) -> tuple[dict[str, PiecewiseLinear], str]:
    """(damping functions by rate, reason): the scenario's when it gives them,
    else `fast_damping`."""
    if given is not None:
        return given, "scenario damping kept: given explicitly"
    return fast_damping(), ("fast damping: the drive at its top speed, the arm "
                            "reaching out as the base nears the goal")
