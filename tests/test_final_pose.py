"""The pilot's final pose for a confined goal: the confinement decided from the
obstacles alone, the stages of the final pose transition by transition (no
diagram), and a shelf scene reached through them without a contact."""

import dataclasses
import math
import types

import numpy as np
import pytest
from test_pilot_stages import straight_motion

from mmdrake.pilot import final_pose, tuck
from mmdrake.pilot.commanded_base import hold_command
from mmdrake.pilot.confinement import approach_directions, is_confined, sides_in_range
from mmdrake.pilot.motion_plan import TimedMotion
from mmdrake.pilot.stages import schema_settings, step
from mmdrake.pilot.state import FinalPose, PilotState, Plans, Reading, Rules, Stage

GOAL = (3.0, 0.0, 0.6)
RULES = Rules(patience=1.5, give_up_after=15.0, plan_first=True, progress=0.01,
              resume=0.25, waist_pinned=2.5, check_period=0.1)
FINAL = FinalPose(base=(2.5, 0.0), arm=(0.0, 1.0, 1.0, 0.5, 0.0), approach=(2.15, 0.0))


def box(center, size):
    return types.SimpleNamespace(shape=types.SimpleNamespace(size=size),
                                 position=center)


def cubby(goal, open_side=-1):
    """Five boards round `goal`, 0.2 m off it, open toward x = open_side."""
    x, y, z = goal
    back = x - open_side * 0.25
    return [box((back, y, z), (0.02, 0.44, 0.44)),
            box((x, y - 0.21, z), (0.5, 0.02, 0.44)),
            box((x, y + 0.21, z), (0.5, 0.02, 0.44)),
            box((x, y, z - 0.15), (0.5, 0.44, 0.02)),
            box((x, y, z + 0.2), (0.5, 0.44, 0.02))]


def test_a_goal_inside_a_cubby_is_confined_and_its_open_side_is_the_way_out():
    boards = cubby(GOAL)
    assert sides_in_range(boards, GOAL, 0.35) == {(0, 1), (1, 1), (1, -1), (2, 1),
                                                  (2, -1)}
    assert is_confined(boards, GOAL, 0.35)
    ways = approach_directions(boards, GOAL, 0.35, base=(2.5, 0.1))
    assert ways[0] == (-1.0, 0.0)


def test_obstacles_on_two_sides_or_out_of_range_do_not_confine():
    near = [box((3.3, 0.0, 0.6), (0.2, 0.2, 0.2)), box((3.0, 0.3, 0.6), (0.2, 0.2, 0.2))]
    assert not is_confined(near, GOAL, 0.35)
    far = cubby(GOAL)
    assert not is_confined(far, GOAL, 0.1)  # every board 0.15 m off or more
    assert not is_confined([], GOAL, 0.35)


def test_spheres_and_cylinders_count_on_the_side_of_their_nearest_point():
    ball = types.SimpleNamespace(shape=types.SimpleNamespace(radius=0.1),
                                 position=(3.0, 0.0, 0.9))
    post = types.SimpleNamespace(shape=types.SimpleNamespace(radius=0.1, length=2.0),
                                 position=(3.0, -0.3, 1.0))
    assert sides_in_range([ball, post], GOAL, 0.35) == {(2, 1), (1, -1)}


def plans(motion=None, final=FINAL):
    return Plans(GOAL, motion, None, final=final)


def reading(t, d=1.0, base=(0.0, 0.0), error=1.0, approach=1.0, offset=1.0):
    return Reading(time=t, goal_distance=d, base=base, waist=0.0, detour=0.0,
                   configuration_error=error, approach_offset=approach,
                   final_offset=offset)


def test_with_a_final_pose_the_timed_motion_ends_at_its_approach():
    p = plans(straight_motion())
    s, _ = step(PilotState(), reading(0.0), RULES, p)
    assert s.stage == Stage.TIMED
    s, _ = step(s, reading(0.5, base=(1.0, 0.0), approach=0.5), RULES, p)
    assert s.stage == Stage.TIMED  # still 0.5 m from the approach, though in reach
    s, events = step(s, reading(1.0, base=(1.8, 0.0), approach=0.1), RULES, p)
    assert s.stage == Stage.CONFIGURE and events[0].action == "final pose"


def test_without_a_timed_motion_the_final_pose_starts_at_once():
    s, _ = step(PilotState(), reading(0.0), RULES, plans())
    assert s.stage == Stage.CONFIGURE


def test_the_arm_in_the_pose_and_the_base_at_the_approach_start_the_insertion():
    s = PilotState(stage=Stage.CONFIGURE, route_best=1.0)
    s, _ = step(s, reading(0.1, error=0.04, approach=0.1), RULES, plans())
    assert s.stage == Stage.CONFIGURE  # the base not there yet
    s, events = step(s, reading(0.2, error=0.04, approach=0.01, offset=0.35), RULES,
                     plans())
    assert s.stage == Stage.INSERT and events[0].action == "insert"
    assert s.route_best == 0.35


def test_an_arm_stalled_on_the_way_to_the_pose_starts_the_insertion_anyway():
    s = PilotState(stage=Stage.CONFIGURE, route_best=0.5, route_time=0.0)
    s, _ = step(s, reading(1.4, error=0.5), RULES, plans())
    assert s.stage == Stage.CONFIGURE
    s, _ = step(s, reading(1.5, error=0.5), RULES, plans())
    assert s.stage == Stage.INSERT


def test_the_insertion_ends_at_the_pose_place_or_when_the_base_stalls():
    s = PilotState(stage=Stage.INSERT, route_best=0.35, route_time=0.0)
    s, _ = step(s, reading(0.5, offset=0.2), RULES, plans())
    assert s.stage == Stage.INSERT and s.route_time == 0.5
    there, _ = step(s, reading(0.6, offset=0.01), RULES, plans())
    assert there.stage == Stage.REACH and there.best_time == 0.6
    stalled, _ = step(s, reading(2.0, offset=0.2), RULES, plans())
    assert stalled.stage == Stage.REACH


def test_a_stalled_reach_hands_the_base_back_in_the_final_approach():
    s = PilotState(stage=Stage.REACH, best=0.1, best_time=0.0)
    s, _ = step(s, reading(1.0, d=0.1), RULES, plans())
    assert s.stage == Stage.REACH
    s, events = step(s, reading(1.5, d=0.1), RULES, plans())
    assert s.stage == Stage.FINAL and events[0].action == "final approach"


def test_the_final_pose_stages_set_the_schemas():
    for stage in (Stage.CONFIGURE, Stage.INSERT):
        held = schema_settings(stage, True)
        assert held.goal_scale == 0.0 and held.configuration_gain > 0.0
        assert held.repulsion_scale == final_pose.CONFIGURE_REPULSION
    timed = schema_settings(Stage.TIMED, True)
    assert timed.goal_scale == 0.0 and timed.repulsion_scale == 1.0
    assert schema_settings(Stage.TIMED) == dataclasses.replace(
        timed, goal_scale=1.0, configuration_gain=0.0)
    reach = schema_settings(Stage.REACH, True)
    assert reach.goal_scale == 1.0 and reach.configuration_gain == 0.0
    assert final_pose.place(Stage.CONFIGURE, plans()) == FINAL.approach
    assert final_pose.place(Stage.INSERT, plans()) == FINAL.base
    assert final_pose.place(Stage.TIMED, plans()) is None


@pytest.mark.parametrize("steer", [0.0, math.pi, 0.3])
def test_the_hold_command_drives_the_base_to_its_place(steer):
    x, y, s = 0.0, 0.0, steer
    for _ in range(400):
        rate, speed = hold_command((0.3, 0.1), x, y, s, top=0.3)
        assert abs(speed) <= 0.3 + 1e-12
        s += 0.01 * rate
        x += 0.01 * speed * math.cos(s)
        y += 0.01 * speed * math.sin(s)
    assert math.hypot(x - 0.3, y - 0.1) < 0.01


def test_a_shelf_scene_is_reached_through_the_final_pose_without_a_contact():
    from mmdrake.sim.session import run_scenario
    from mmdrake.tools import scenes
    s = scenes.make_scene(0, 1, "shelf")
    result = run_scenario(s)
    assert result.status == "reached"
    actions = [e["action"] for e in result.report["pilot_events"]]
    assert actions[:2] == ["damping", "final pose"] and "insert" in actions
    assert result.report["min_clearance"] > 0.0


def door_walls(width=1.0, at=2.0):
    """A wall across y = `at`, 2 m high, with a door `width` wide round x = 0."""
    half = width / 2
    return [box((-half - 2.0, at, 1.0), (4.0, 0.15, 2.0)),
            box((half + 2.0, at, 1.0), (4.0, 0.15, 2.0))]


def test_walls_are_the_obstacles_from_the_floor_to_above_tuck_top():
    low = box((0.0, 0.0, 0.5), (0.3, 0.3, 1.0))
    high_shelf = box((0.0, 0.0, 1.8), (0.3, 0.3, 0.2))
    assert tuck.walls([low, high_shelf]) == []
    assert len(tuck.walls(door_walls())) == 2


def test_a_door_is_a_gap_and_a_single_wall_beside_the_way_is_not():
    fps = tuck.walls(door_walls())
    assert tuck.in_gap(fps, 0.0, 2.0, math.pi / 2)
    assert not tuck.in_gap(fps, 0.0, 0.0, math.pi / 2)  # 2 m before the wall
    one = tuck.walls(door_walls()[:1])
    assert not tuck.in_gap(one, 0.0, 2.0, math.pi / 2)


def test_the_gap_spans_of_a_motion_through_a_door_cover_the_door_and_more():
    n = 81
    states = np.column_stack([np.zeros(n), np.linspace(0.0, 4.0, n), np.zeros(n)])
    motion = TimedMotion(0.05, states, np.zeros((n, 2)))
    spans = tuck.gap_spans(motion, tuck.walls(door_walls()), (-1.0, 4.0, 0.6), 2.5)
    assert len(spans) == 1
    a0, a1, waist = spans[0]
    assert a0 < 2.0 - tuck.TUCK_AHEAD < 2.0 < a1
    assert -2.5 <= waist <= 2.5 and waist > math.pi / 2  # toward the goal, up and left


def test_the_timed_motion_tucks_the_arm_in_a_gaps_span_and_untucks_past_it():
    p = Plans(GOAL, straight_motion(4.0, 81), None,
              gaps=lambda motion: ((1.0, 2.0, 0.3),))
    s, _ = step(PilotState(), reading(0.0), RULES, p)
    assert s.stage == Stage.TIMED
    s, events = step(s, reading(0.5, base=(1.2, 0.0)), RULES, p)
    assert s.stage == Stage.TUCKED and events[0].action == "tuck"
    assert schema_settings(Stage.TUCKED).goal_scale == 0.0
    s, events = step(s, reading(1.0, base=(2.3, 0.0)), RULES, p)
    assert s.stage == Stage.TIMED and events[0].action == "untuck"


def test_without_gaps_the_timed_motion_never_tucks():
    p = Plans(GOAL, straight_motion(4.0, 81), None)
    s, _ = step(PilotState(), reading(0.0), RULES, p)
    for t, x in ((0.5, 1.2), (1.0, 2.3)):
        s, _ = step(s, reading(t, base=(x, 0.0)), RULES, p)
        assert s.stage == Stage.TIMED


def test_the_arm_is_tucked_while_the_base_passes_a_door():
    from mmdrake.sim.session import run_scenario
    from mmdrake.tools import scenes
    s = scenes.make_scene(0, 1, "doorway")
    result = run_scenario(s)
    assert result.status == "reached"
    assert result.report["min_clearance"] > 0.0
    wall = next(ob for ob in s.obstacles if ob.name == "wall_0")
    axis = 0 if wall.shape.size[0] < wall.shape.size[1] else 1
    q = np.asarray(result.trajectory["q"])
    idx = {n: i for i, n in enumerate(("base_x", "base_y"))}
    along = q[:, idx["base_x"] if axis == 0 else idx["base_y"]]
    in_door = np.abs(along - wall.position[axis]) < 0.3
    assert in_door.any()
    shoulder = q[in_door, 4]
    assert np.all(np.abs(shoulder) < 0.35)  # upright: nothing sticks out sideways
