"""The arm tucked for the rest of a timed motion stalled far from its end (issue
22): once, the base held until the arm is upright, the pose in reserve handed over
at the motion's end; clutter seeds 206 and 13 reached."""

import numpy as np
from test_pilot_stages import (
    RULES,
    actions,
    driving,
    plans,
    reading,
    state,
    straight_motion,
)

from mmdrake.pilot.final_pose import fallback_start
from mmdrake.pilot.retuck import RETUCK_LEFT, TUCKED, retuck_start, tuck_switch, tucked
from mmdrake.pilot.stages import step
from mmdrake.pilot.state import FinalPose, Stage
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes


def test_a_stall_far_from_the_end_tucks_the_arm_once():
    motion = straight_motion(length=RETUCK_LEFT + 1.0)
    p = plans(None, motion)
    new, events = step(driving(motion), reading(1.5, d=3.0), RULES, p)
    assert new.stage == Stage.TUCKED and new.retucked == 1 and new.route_time == 1.5
    assert actions(events) == ["tuck"]
    # Tucked, it stays so to the motion's end (no span says untuck) ...
    assert tuck_switch(new, 1.6, p) == (new, ())
    # ... and stalled again, the base goes back to the schemas.
    again, events = step(new, reading(3.0, d=3.0), RULES, p)
    assert again.stage == Stage.NOMINAL and actions(events) == ["route stalled"]


def test_no_tuck_near_the_end_or_a_second_time():
    s = driving(straight_motion())
    assert retuck_start(s, 1.5, RETUCK_LEFT) is None
    assert retuck_start(s, 1.5, RETUCK_LEFT + 0.1) is not None
    assert retuck_start(driving(straight_motion(), retucked=1), 1.5, 5.0) is None


def test_the_pose_in_reserve_is_handed_over_as_a_tucked_motion_ends():
    # The motion done near the pose in reserve, the waist close to its: without the
    # tuck after a stall the reactive layer reaches on; with it, the pose unfolds.
    p = plans()
    p.fallback = FinalPose(base=(2.0, 0.3), arm=(0.0, 1.0, 1.0, 0.5, 0.0),
                           approach=(2.0, 0.3), carry=(0.0, 0.0, 0.0, 0.0, 0.0))
    r = reading(3.0, base=(2.0, 0.0))
    assert fallback_start(state(Stage.TUCKED), r, p, wound=True) is None
    new, events = fallback_start(state(Stage.TUCKED, retucked=1), r, p, wound=True)
    assert new.stage == Stage.CONFIGURE and "tucked after a stall" in events[0].reason


def test_the_arm_counts_as_tucked_upright_whatever_the_waist():
    assert tucked(np.array([2.5, 0.0, 0.0, 0.0, 0.0]))
    assert tucked(np.array([0.0, TUCKED / 2, 0.0, 0.0, 0.0]))
    assert not tucked(np.array([0.0, -1.19, -0.48, 0.01, 0.0]))


def test_clutter_seed_206_reached_with_the_arm_tucked_after_a_stall():
    # Seed 206 (K = 20): the arm, leaning back toward the goal behind a tall box,
    # meets the box and the damper stops the base 4.9 m short of the motion's end.
    r = run_scenario(scenes.make_scene(206, 20, "clutter"))
    assert r.status == "reached" and r.report["min_clearance"] > 0.0
    assert any(e["action"] == "tuck" and "stalled" in e["reason"]
               for e in r.report["pilot_events"])


def test_clutter_seed_13_reached_through_the_pose_in_reserve_after_the_tuck():
    # Seed 13: the gripper on a box 3 m short of the motion's end; tucked, the
    # motion ends near the goal, where the reactive reach alone stalls (timeout).
    r = run_scenario(scenes.make_scene(13, 20, "clutter"))
    assert r.status == "reached" and r.report["min_clearance"] > 0.0
    events = r.report["pilot_events"]
    assert any("tucked after a stall" in e["reason"] for e in events)
