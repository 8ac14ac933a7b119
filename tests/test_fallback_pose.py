"""The pose in reserve for a goal among obstacles (issue 22): handed to the arm
once, where the timed motion ends with the waist wound the wrong way round far
from it or the reactive layer stalls near it, and a clutter scene reached
through it."""

import dataclasses

from test_pilot_stages import RULES, plans, reading, state, straight_motion

from mmdrake.pilot.final_pose import FALLBACK_NEAR, FALLBACK_WAIST, fallback_start
from mmdrake.pilot.stages import step
from mmdrake.pilot.state import FinalPose, Stage
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes

POSE = FinalPose(base=(2.0, 0.3), arm=(-1.6, 1.0, 1.0, 0.5, 0.0), approach=(2.0, 0.3),
                 carry=(-1.6, 0.0, 0.0, 0.0, 0.0))


def with_pose(motion=None):
    p = plans(motion=motion)
    p.fallback = POSE
    return p


def test_the_pose_is_handed_over_once_and_only_near_its_place():
    p = with_pose()
    s = state(best=0.4, best_time=0.0)
    near = reading(2.0, base=(2.0, 0.0))
    far = reading(2.0, base=(2.0 - FALLBACK_NEAR - 0.4, 0.0))
    assert fallback_start(s, far, p) is None
    assert fallback_start(s, near, plans()) is None  # no pose in reserve
    new, events = fallback_start(s, near, p)
    assert new.stage == Stage.CONFIGURE and new.fallbacks == 1
    assert [e.action for e in events] == ["final pose"]
    assert fallback_start(new, near, p) is None


def test_at_the_motion_s_end_only_a_waist_wound_far_from_the_pose_s():
    p = with_pose()
    s = state(Stage.TIMED)
    close = dataclasses.replace(reading(2.0, base=(2.0, 0.0)), waist=-1.6 + FALLBACK_WAIST,
                                detour=-1.0)
    short = dataclasses.replace(close, waist=3.0, detour=0.0)  # the short way is open
    wound = dataclasses.replace(close, waist=3.0)
    assert fallback_start(s, close, p, wound=True) is None
    assert fallback_start(s, short, p, wound=True) is None
    assert fallback_start(s, wound, p, wound=True)[0].stage == Stage.CONFIGURE


def test_a_stall_hands_over_the_pose_instead_of_the_escapes():
    # Stalled far from the goal's final range: without a pose the escapes go on.
    s = state(best=1.0, best_time=0.0)
    r = reading(1.5, d=1.0, base=(2.0, 0.0))
    assert step(s, r, RULES, plans())[0].stage == Stage.ESCAPING
    new, _ = step(s, r, RULES, with_pose())
    assert new.stage == Stage.CONFIGURE
    # The timed motion done with the waist wound round: the pose at once.
    p = with_pose(straight_motion())
    done = dataclasses.replace(reading(3.0, base=(2.0, 0.0)), waist=3.0, detour=-1.0)
    assert step(state(Stage.TIMED, index=40), done, RULES, p)[0].stage == Stage.CONFIGURE


def test_a_clutter_scene_reached_through_the_pose_in_reserve():
    # Held-out seed 127 (K = 20): the base passes the goal, the waist winds to its
    # limit the wrong way round, and unwinding it among the obstacles fails.
    r = run_scenario(scenes.make_scene(127, 20, "clutter"))
    assert r.status == "reached" and r.report["min_clearance"] > 0.0
    assert any(e["action"] == "final pose" and "reserve" in e["reason"]
               for e in r.report["pilot_events"])
