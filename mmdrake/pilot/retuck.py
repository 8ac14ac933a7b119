"""The arm tucked over the base along the timed motion: through the spans planned
before the start (`tuck`, `carry`), and for the rest of the motion after a stall
(beyond the paper; paper 6: the planner will "reconfigure parameters or schemas
as necessary").

Along a timed motion that does not carry the arm, the schemas move the arm while
the base is driven: in clutter the arm, reaching for a goal still far away, can
meet an obstacle beside the way, and the velocity damper then stops the base
with it (the motion stalls). Once a run, when the motion stalls farther than
RETUCK_LEFT from its end, the pilot pulls the arm upright over the base, the
waist held where it is (stage TUCKED, the goal's pull off), the base held until
it is (`tucked`: moving both at once, the damper would stop both), and drives
the rest of the motion so; at its end the goal's pull takes the arm as after any timed
motion.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mmdrake.pilot.state import PilotState, Plans, Stage, Transition
from mmdrake.pilot.state import transition_to as _to
from mmdrake.pilot.tuck import span_at

RETUCK_LEFT = 1.0  # m: a stall farther than this from the motion's end: the arm tucked
TUCKED = 0.1  # rad: the arm's bends this near upright: tucked (the base drives on)


def tucked(arm) -> bool:
    """Whether the arm's joints (ARM_JOINTS order) are upright but for the waist,
    within TUCKED: until then the base is held."""
    return float(np.linalg.norm(np.asarray(arm)[1:])) <= TUCKED


def retuck_start(s: PilotState, t: float, remaining: float) -> Transition | None:
    """Once, in stage TIMED, with more than RETUCK_LEFT (m) `remaining` of the
    stalled motion: TUCKED for the rest of it (`retucked`), the patience anew."""
    if s.retucked or s.stage != Stage.TIMED or remaining <= RETUCK_LEFT:
        return None
    return _to(s, t, "tuck", f"the timed motion stalled {remaining:.2f} m short of "
               "its end: the arm tucked over the base for the rest of it, the goal's "
               "pull off", stage=Stage.TUCKED, retucked=1, route_time=t, best_time=t)


def tuck_switch(s: PilotState, t: float, plans: Plans) -> Transition:
    """TIMED and TUCKED on the timed motion: tucked within a span (a gap's, or
    one of hanging obstacles, whose fourth entry says so), and all the way once
    tucked after a stall (`retuck_start`)."""
    if s.retucked:
        if s.stage == Stage.TIMED:  # resumed after yielding
            return dataclasses.replace(s, stage=Stage.TUCKED), ()
        return s, ()
    if not plans.tuck_spans:
        return s, ()
    span = span_at(plans.tuck_spans, float(plans.arc[s.index]))
    if span is not None and s.stage == Stage.TIMED:
        what = span[3] if len(span) > 3 else "a gap between walls"
        return _to(s, t, "tuck", f"{what} ahead, {span[1] - span[0]:.2f} m "
                   "of the timed motion: the arm tucked over the base through it",
                   stage=Stage.TUCKED)
    if span is None and s.stage == Stage.TUCKED:
        return _to(s, t, "untuck", "past the gap: the goal's pull back on",
                   stage=Stage.TIMED)
    return s, ()
