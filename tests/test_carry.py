"""The timed motion with the arm carried tucked under hanging obstacles: the carry
map's clearances, when the pilot plans on it, the spans the arm is tucked in, and
a scene whose only way passes beside a hanging box reached without a contact."""

import math
import types

import numpy as np
from test_final_pose import RULES, reading
from test_pilot_stages import straight_motion

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.pilot import carry
from mmdrake.pilot.motion_plan import TIMED_HEIGHT, TIMED_MARGIN, needs_carry, plan_to_reach
from mmdrake.pilot.navigator import BaseMap, goal_region
from mmdrake.pilot.stages import step
from mmdrake.pilot.state import PilotState, Plans, Stage
from mmdrake.pilot.tuck import TUCK_AFTER, TUCK_AHEAD

WAIST = 2.6
START = (1.0, 3.8, 0.0)
GOAL = (6.0, 3.8, 0.8)


def box(center, size):
    return types.SimpleNamespace(shape=types.SimpleNamespace(size=size), position=center)


def fence(hanging=True):
    """A low fence across x = 3.5 with a gap 1.2 m wide (y 3.4 to 4.6), and a box
    hanging at 0.9 to 1.3 m over the gap's upper part (y from 4.1)."""
    out = [box((3.5, 1.7, 0.3), (0.3, 3.4, 0.6)), box((3.5, 6.3, 0.3), (0.3, 3.4, 0.6))]
    if hanging:
        out.append(box((3.5, 4.75, 1.1), (0.6, 1.3, 0.4)))
    return out


def test_only_obstacles_above_the_base_and_below_the_carry_top_hang():
    low, high, above = (box((0, 0, 0.3), (1, 1, 0.6)), box((0, 0, 1.1), (1, 1, 0.4)),
                        box((0, 0, 2.0), (1, 1, 0.2)))
    assert carry.hanging([low, high, above]) == [high]


def test_the_carry_map_keeps_the_base_off_low_obstacles_and_the_arm_off_hanging_ones():
    low, high = box((2.0, 2.0, 0.3), (0.2, 0.2, 0.6)), box((6.0, 6.0, 1.1), (0.2, 0.2, 0.4))
    cmap = carry.CarryMap([low, high], 0.0, 8.0)
    ordinary = BaseMap([low, high], 0.0, 8.0, top=TIMED_HEIGHT)
    for x, y, gap, radius in ((2.5, 2.0, 0.4, BASE_RADIUS),
                              (6.5, 6.0, 0.4, carry.CARRY_RADIUS)):
        i, j = cmap.index(x, y)
        centre = cmap.point(i, j)
        d = abs(centre[0] - x) + gap  # the cell's centre to the box's face
        assert math.isclose(cmap.clearance[i, j], d - radius, abs_tol=1e-9)
    i, j = cmap.index(6.5, 6.0)
    assert ordinary.clearance[i, j] < cmap.clearance[i, j]  # the base's radius there


def test_a_hanging_box_over_the_only_gap_blocks_the_ordinary_map_not_the_carry_map():
    obstacles = fence()
    ordinary = BaseMap(obstacles, 0.0, 8.0, top=TIMED_HEIGHT)
    assert carry.blocked(ordinary, GOAL, START, TIMED_MARGIN, 0.05, WAIST)
    cmap = carry.CarryMap(obstacles, 0.0, 8.0)
    assert not carry.blocked(cmap, GOAL, START, TIMED_MARGIN, 0.05, WAIST)
    assert carry.joined(cmap, goal_region(cmap, GOAL, 0.05, WAIST), START, TIMED_MARGIN)
    assert needs_carry(obstacles, 8.0, GOAL, START, WAIST)
    assert not needs_carry(fence(hanging=False), 8.0, GOAL, START, WAIST)


def test_a_deferred_carry_map_fills_to_the_same_clearance():
    whole = carry.CarryMap(fence(), 0.0, 8.0, window=(2.0, 2.0, 6.0, 6.0))
    parts = carry.CarryMap(fence(), 0.0, 8.0, window=(2.0, 2.0, 6.0, 6.0), deferred=True)
    while not parts.fill(500):
        pass
    assert np.array_equal(whole.clearance, parts.clearance)


def test_the_carried_motion_passes_the_gap_and_is_tucked_beside_the_hanging_box():
    obstacles = fence()
    plan = plan_to_reach(obstacles, 8.0, GOAL, START, WAIST)
    assert plan.carried
    plan.advance()
    motion = plan.motion
    assert motion is not None and motion.carried
    through = np.abs(motion.states[:, 0] - 3.5) < 0.2
    assert through.any() and np.all(motion.states[through, 1] < 4.1 - carry.CARRY_RADIUS)
    spans = carry.overhead_spans(motion, obstacles, GOAL, WAIST)
    assert len(spans) == 1
    a0, a1, waist, what = spans[0]
    arc = motion.arc
    assert a0 < arc[through].min() - TUCK_AHEAD + 1e-9
    assert a1 > arc[through].max() + TUCK_AFTER - 1e-9
    assert abs(waist) < 0.5 and "hanging" in what  # toward the goal, along +x
    # Only a carried motion is tucked by hanging obstacles.
    spans_of = carry.tuck_spans([], obstacles, GOAL, WAIST)
    assert spans_of(motion) == spans
    assert spans_of(straight_motion(4.0, 81)) == ()


def test_a_search_done_before_the_pilot_gets_it_is_its_motion_at_the_start():
    done = types.SimpleNamespace(done=True, motion=straight_motion(4.0, 81),
                                 advance=lambda budget=None: True)
    plans = Plans((5.0, 0.0, 0.6), None, None, search=done)
    plans.prepare()
    assert not plans.planning_at(0) and plans.motion is done.motion
    s, _ = step(PilotState(), reading(0.0), RULES, plans)
    assert s.stage == Stage.TIMED  # driven from the start, not searched on


def test_the_only_way_beside_a_hanging_box_is_driven_tucked_without_a_contact():
    from mmdrake.sim import config as sc
    from mmdrake.sim.session import run_scenario

    s = sc.Scenario(name="carried", start=sc.Start(base_x=START[0], base_y=START[1]),
                    room=sc.Room(size=[8.0, 8.0]),
                    goal=list(GOAL),
                    obstacles=[sc.Obstacle(name=f"o{i}", position=list(b.position),
                                           shape=sc.Box(size=list(b.shape.size)))
                               for i, b in enumerate(fence())])
    result = run_scenario(s)
    assert result.status == "reached"
    assert result.report["min_clearance"] > 0.0
    actions = [e["action"] for e in result.report["pilot_events"]]
    assert "final pose" in actions or "carried" in actions
    q = np.asarray(result.trajectory["q"])
    assert np.any(np.abs(q[:, 0] - 3.5) < 0.2)  # through the gap
