"""The pilot's choice of damping functions before the run (paper section 6: "the
planner will select the type of damping functions to be used as well as their
parameterization"), and 4.4: the "Frankenstein walk" of constant damping, the
arm stretched out while the base travels, "needs to be avoided ... when lifting a
heavy object")."""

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


# A payload from this mass on is heavy: half the A251's nominal payload (paper 5.1:
# 2.2 lb, 1 kg), where holding the arm stretched out costs the shoulder a sixth more
# torque than the arm alone.
HEAVY_PAYLOAD = 0.5  # kg


def late_preshaping_damping() -> dict[str, PiecewiseLinear]:
    """Damping for a heavy payload (figure 2's kind, paper 4.4): the base as in
    `fast_damping`; the arm joints 6.0 beyond 1.8 m from the goal, falling to 0.3
    within 1.2 m. Far from the goal the arm barely moves, holding the load close
    over the base; it preshapes as the base arrives. The arm is fully free a little
    beyond its reach: where the base stops (the timed motion ends with the goal
    within the arm's reach) the arm is as quick as with `fast_damping`, so it does
    not creep toward the goal too slowly for the pilot's progress check."""
    arm = PiecewiseLinear([1.2, 1.8], [0.3, 6.0])
    return {"steer": PiecewiseLinear([], [0.5]), "drive": PiecewiseLinear([], [0.4]),
            "waist": arm, "shoulder": arm, "elbow": arm, "wrist_tilt": arm,
            "wrist_twist": arm}


def choose_damping(given: dict[str, PiecewiseLinear] | None, payload: float = 0.0
                   ) -> tuple[dict[str, PiecewiseLinear], str]:
    """(damping functions by rate, reason): the scenario's when it gives them,
    `late_preshaping_damping` for a payload of HEAVY_PAYLOAD kg or more, else
    `fast_damping`."""
    if given is not None:
        return given, "scenario damping kept: given explicitly"
    if payload >= HEAVY_PAYLOAD:
        return late_preshaping_damping(), (
            f"late-preshaping damping (figure 2's kind): a {payload:g} kg payload is "
            f"heavy (from {HEAVY_PAYLOAD:g} kg), so the arm stays in over the base "
            f"and reaches out only within 1.2 m of the goal, not stretched out while "
            f"the base travels (paper 4.4)")
    return fast_damping(), ("fast damping: the drive at its top speed, the arm "
                            "reaching out as the base nears the goal")
