"""The seeded scene generator: deterministic, well-placed, replayable by `mmdrake run`."""

import dataclasses
import math

import numpy as np
import pytest

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.config import AvoidObstaclesConfig, ScenarioError, point_in_obstacle
from mmdrake.sim.loading import load_scenario
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes
from mmdrake.tools.cli import main

SEEDS = range(60)


def _obstacle(ob: dict):
    return scenes._obstacle_object(ob)


def test_same_seed_same_scene_and_different_seeds_differ():
    for family in scenes.FAMILIES:
        a = scenes.scene_data(7, 5, family)
        assert a == scenes.scene_data(7, 5, family)
        assert a != scenes.scene_data(8, 5, family)
    goals = {tuple(scenes.scene_data(s, 0)["goal"]) for s in SEEDS}
    assert len(goals) == len(SEEDS)


def test_start_and_goal_shared_across_k_and_families_and_obstacles_nested():
    for seed in range(10):
        ref = scenes.scene_data(seed, 0)
        for family in scenes.OPEN_FAMILIES:
            k5 = scenes.scene_data(seed, 5, family)
            assert k5["start"] == ref["start"] and k5["goal"] == ref["goal"]
            k1 = scenes.scene_data(seed, 1, family)
            assert k5["obstacles"][:1] == k1["obstacles"]
            assert len(k5["obstacles"]) == 5


@pytest.mark.parametrize("family", scenes.OPEN_FAMILIES)
def test_scene_bounds_and_nothing_over_the_start_or_the_goal(family):
    for seed in SEEDS:
        d = scenes.scene_data(seed, 5, family)
        start = np.array([d["start"]["base_x"], d["start"]["base_y"]])
        goal = np.array(d["goal"])
        assert 2.0 <= np.linalg.norm(goal[:2] - start) <= 5.0
        assert 0.4 <= goal[2] <= 0.9
        assert np.all((goal[:2] > 0) & (goal[:2] < scenes.ROOM))
        for ob in d["obstacles"]:
            shape, pos = ob["shape"], ob["position"]
            kind = shape["__tag__"]
            if family == "spheres":
                assert kind == "Sphere"
            if family == "floor":
                assert kind in ("Box", "Cylinder")
            if kind == "Box":
                assert all(0.2 <= v <= 0.5 for v in shape["size"][:2])
                assert math.isclose(pos[2], shape["size"][2] / 2, abs_tol=1e-4)
            else:
                assert 0.1 <= shape["radius"] <= 0.25
            if kind == "Cylinder":
                assert math.isclose(pos[2], shape["length"] / 2, abs_tol=1e-4)
            solid = _obstacle(ob)
            # Not over the goal, with a margin.
            assert not point_in_obstacle(goal, solid, margin=0.1)
            # Not over the start footprint: no point of the base disc is inside.
            for a in np.linspace(0, 2 * np.pi, 24, endpoint=False):
                for r in (0.0, BASE_RADIUS / 2, BASE_RADIUS + 0.1):
                    p = [start[0] + r * np.cos(a), start[1] + r * np.sin(a), pos[2]]
                    assert not point_in_obstacle(p, solid)


def test_scenes_build_with_a_free_start():
    # build_diagram raises ScenarioError if the robot touches an obstacle at the start.
    for seed in range(8):
        for family in scenes.OPEN_FAMILIES:
            built = build_diagram(scenes.make_scene(seed, 5, family))
            assert len(built.obstacle_names) == 5


def test_warehouse_racks_leave_two_gaps_a_row_and_the_goal_across_the_hall():
    detours = 0
    for seed in range(20):
        d = scenes.scene_data(seed, 5, "warehouse")
        assert d["room"]["size"] == [scenes.WAREHOUSE] * 2
        start = np.array([d["start"]["base_x"], d["start"]["base_y"]])
        goal = np.array(d["goal"])
        assert np.linalg.norm(goal[:2] - start) > 35.0 and 0.5 <= goal[2] <= 0.9
        racks = [ob for ob in d["obstacles"] if ob["name"].startswith("rack_")]
        assert len(d["obstacles"]) == len(racks) + 5
        for y in scenes.RACK_ROWS:
            row = sorted((ob["position"][0] - ob["shape"]["size"][0] / 2,
                          ob["position"][0] + ob["shape"]["size"][0] / 2)
                         for ob in racks if ob["position"][1] == y)
            assert len(row) == 3 and row[0][0] == pytest.approx(0.0, abs=1e-3)
            assert row[-1][1] == pytest.approx(scenes.WAREHOUSE, abs=1e-3)
            gaps = [b[0] - a[1] for a, b in zip(row[:-1], row[1:], strict=True)]
            assert gaps == pytest.approx([scenes.RACK_GAP] * 2, abs=1e-3)
        for ob in d["obstacles"]:
            assert not point_in_obstacle(goal, _obstacle(ob), margin=0.1)
        assert scenes.reachable(d)
        detours += scenes.route_time_lower_bound(d) > 1.02 * scenes.time_lower_bound(d)
    assert detours >= 10  # the racks' gaps are mostly off the straight line


def test_write_scene_replays_with_mmdrake_run(tmp_path, capsys):
    path = scenes.write_scene(tmp_path / "s.yaml", 3, 2, "floor")
    loaded = load_scenario(path)
    expected = scenes.make_scene(3, 2, "floor")
    assert dataclasses.asdict(loaded) == dataclasses.asdict(expected)
    assert main(["run", str(path), "--duration", "0.5", "--out", str(tmp_path)]) == 0
    assert "scene_floor_s3_k2" in capsys.readouterr().out


def test_overrides_reach_the_scenario_and_bad_overrides_are_named():
    gain = {"controller": {"avoid_obstacles": {"gain": 6.0}}}
    s = scenes.make_scene(1, 1, overrides=gain)
    assert s.controller.avoid_obstacles.gain == 6.0
    assert s.controller.avoid_obstacles.influence == AvoidObstaclesConfig().influence
    with pytest.raises(ScenarioError, match="controller.avoid_obstacles.gian"):
        scenes.make_scene(1, 1, overrides={"controller": {"avoid_obstacles": {"gian": 1}}})


@pytest.mark.parametrize("args", [(-1, 1, "mixed"), (1, -2, "mixed"), (1, 1, "trees"),
                                  (1.5, 1, "mixed"), (1, 99, "mixed")])
def test_bad_scene_arguments(args):
    with pytest.raises(ValueError):
        scenes.scene_data(*args)


def test_base_reachable_open_and_walled_in():
    d = scenes.scene_data(4, 0)
    assert scenes.base_reachable(d)
    gx, gy, _ = d["goal"]
    # A ring of floor boxes around the goal, 1.5 m out: the base cannot get in reach.
    ring = []
    for i, a in enumerate(np.linspace(0, 2 * np.pi, 40, endpoint=False)):
        ring.append({"name": f"w{i}", "shape": {"__tag__": "Box", "size": [0.3, 0.3, 1.0]},
                     "position": [gx + 1.5 * np.cos(a), gy + 1.5 * np.sin(a), 0.5]})
    assert not scenes.base_reachable({**d, "obstacles": ring})
    # The same ring of spheres floating above the base does not block it.
    high = [{**ob, "shape": {"__tag__": "Sphere", "radius": 0.15},
             "position": [*ob["position"][:2], 1.2]} for ob in ring]
    assert scenes.base_reachable({**d, "obstacles": high})


def test_time_lower_bound():
    d = {"start": {"base_x": 1.0, "base_y": 1.0}, "goal": [4.0, 5.0, 0.864]}
    # 5 m away, the full 0.66 m reach at shoulder height, at 1.22 m/s.
    assert math.isclose(scenes.time_lower_bound(d), (5.0 - 0.66) / 1.22)


def _progress(steer0, bearing, rates, speeds, dt):
    """Progress along the goal's bearing of a synchro-drive given its steering
    rates and drive speeds per step (explicit Euler: exact for piecewise-constant
    speed along a piecewise-linear wheel angle, to O(dt))."""
    s = steer0 + np.concatenate(([0.0], np.cumsum(rates * dt)))[:-1]
    return float(np.sum(speeds * np.cos(s - bearing) * dt))


@pytest.mark.parametrize("phi,distance", [(0.0, 5.0), (math.pi / 2, 5.0),
                                          (math.pi / 2 + 0.3, 3.0), (1.2, 0.8),
                                          (1.5, 0.3)])
def test_steering_lower_bound_is_met_by_the_fastest_turn_and_beaten_by_none(
        phi, distance):
    """T_steer: the wheels start `phi` off the goal's line. Turning onto it at the
    75 deg/s limit while driving at top speed (forward or back, whichever the
    wheels point nearer) makes exactly D of progress by T_steer; no random
    steering and speed within the limits makes more. Wheels on the line: T_lb."""
    from mmdrake.core.robot import DRIVE_SPEED_LIMIT as V
    from mmdrake.core.robot import STEER_RATE_LIMIT as W

    reach = scenes.horizontal_reach(0.864)
    d = {"start": {"base_x": 0.0, "base_y": 0.0, "steer": 0.3 + phi},
         "goal": [(distance + reach) * math.cos(0.3), (distance + reach) * math.sin(0.3),
                  0.864]}
    t_lb, t = scenes.time_lower_bound(d), scenes.steering_time_lower_bound(d)
    assert t_lb == pytest.approx(distance / V)
    folded = abs((phi + math.pi / 2) % math.pi - math.pi / 2)
    if folded == 0.0:
        assert t == pytest.approx(t_lb)
    if distance > V / W:
        assert t == pytest.approx(t_lb + (folded - math.sin(folded)) / W)
    dt = 1e-4
    n = int(t / dt)
    sign = 1.0 if math.cos(phi) >= 0 else -1.0  # drive back when the wheels point away
    turn = -math.copysign(W, math.sin(phi) * sign) * np.ones(n)
    turn[np.arange(n) * dt * W >= folded] = 0.0
    best = _progress(0.3 + phi, 0.3, turn, sign * V * np.ones(n), dt)
    assert best == pytest.approx(distance, abs=3 * V * dt)
    rng = np.random.default_rng(0)
    for _ in range(200):
        rates = rng.uniform(-W, W, n // 100).repeat(100)
        speeds = rng.uniform(-V, V, n // 100).repeat(100)
        assert _progress(0.3 + phi, 0.3, rates, speeds, dt) < best + 1e-9


def test_goals_below_the_contact_free_height_are_unreachable():
    from mmdrake.core.robot import MIN_CONTACT_FREE_GOAL_HEIGHT

    lows = highs = 0
    for seed in range(60):
        data = scenes.scene_data(seed, 0)
        low = data["goal"][2] < MIN_CONTACT_FREE_GOAL_HEIGHT
        assert scenes.arm_reachable(data) is not low
        assert scenes.reachable(data) == (not low and scenes.base_reachable(data))
        lows += low
        highs += not low
    assert lows and highs  # the generator draws both (goals from 0.4 m)


def test_route_lower_bound_counts_the_obstacles_and_no_run_beats_it():
    open_floor = scenes.scene_data(4, 0, "floor")
    straight = scenes.time_lower_bound(open_floor)
    assert scenes.route_time_lower_bound(open_floor) == pytest.approx(straight, rel=0.02)
    blocked = 0
    for seed in range(6):
        data = scenes.scene_data(seed, 3, "floor")
        route = scenes.route_time_lower_bound(data)
        assert route >= scenes.time_lower_bound(data)
        blocked += route > 1.1 * scenes.time_lower_bound(data)
        result = run_scenario(scenes.make_scene(seed, 3, "floor"))
        if result.status == "reached":
            assert result.report["time_to_goal"] >= route
            steer = scenes.steering_time_lower_bound(data)
            assert result.report["time_to_goal"] >= steer >= scenes.time_lower_bound(data)
    assert blocked >= 2  # three obstacles near the path often block it


def _boxes(d, prefix):
    return [ob for ob in d["obstacles"] if ob["name"].startswith(prefix)]


def _rect(ob):
    c, size = np.array(ob["position"][:2]), np.array(ob["shape"]["size"][:2])
    return c - size / 2, c + size / 2


def test_shelf_goals_sit_inside_a_cubby_open_toward_the_start():
    from mmdrake.tools import scene_structures as st

    for seed in range(30):
        d = scenes.scene_data(seed, 1, "shelf")
        start = np.array([d["start"]["base_x"], d["start"]["base_y"]])
        goal = np.array(d["goal"])
        assert d["start"] == scenes.scene_data(seed, 0)["start"]
        assert goal[:2].tolist() == scenes.scene_data(seed, 0)["goal"][:2]
        plinth = _boxes(d, "shelf_plinth")[0]
        floor = plinth["shape"]["size"][2]
        assert st.SHELF_FLOOR[0] <= floor <= st.SHELF_FLOOR[1]
        assert floor + 0.1 - 1e-4 <= goal[2] <= floor + 0.2 + 1e-4
        lo, hi = _rect(plinth)
        # The open front is the plinth's side nearest the start, 0.12 m from the goal.
        gaps = {(0, -1): goal[0] - lo[0], (0, 1): hi[0] - goal[0],
                (1, -1): goal[1] - lo[1], (1, 1): hi[1] - goal[1]}
        axis, side = max(((a, s) for a, s in gaps),
                         key=lambda k: k[1] * (start[k[0]] - goal[k[0]]))
        assert gaps[(axis, side)] == pytest.approx(st.SHELF_GOAL_DEPTH, abs=2e-4)
        assert side * (start[axis] - goal[axis]) > 1.0
        # The goal's cubby: between two side boards, under the bottom row's board.
        sides = sorted(ob["position"][1 - axis] for ob in _boxes(d, "shelf_side_"))
        assert any(a < goal[1 - axis] < b and b - a == pytest.approx(
            st.SHELF_CUBBY[0] + st.SHELF_BOARD, abs=2e-4)
            for a, b in zip(sides[:-1], sides[1:], strict=True))
        board = _boxes(d, "shelf_board_0")[0]
        assert goal[2] < board["position"][2] - st.SHELF_BOARD / 2
        for ob in d["obstacles"]:
            assert 0 <= ob["position"][0] <= scenes.ROOM
            assert 0 <= ob["position"][1] <= scenes.ROOM
            assert not point_in_obstacle(goal, _obstacle(ob), margin=0.04)


def test_doorway_walls_cross_the_path_with_one_door_off_the_straight_line():
    from mmdrake.tools import scene_structures as st

    detours = 0
    for seed in range(30):
        d = scenes.scene_data(seed, 1, "doorway")
        start = np.array([d["start"]["base_x"], d["start"]["base_y"]])
        goal = np.array(d["goal"])
        walls = _boxes(d, "wall_")
        assert len(walls) == 2 and len(d["obstacles"]) == 3
        thin = [int(np.argmin(w["shape"]["size"][:2])) for w in walls]
        a = thin[0]
        assert thin == [a, a] and walls[0]["position"][a] == walls[1]["position"][a]
        at = walls[0]["position"][a]
        assert (start[a] - at) * (goal[a] - at) < 0     # start and goal either side
        spans = sorted(_rect(w)[0][1 - a] for w in walls), \
            sorted(_rect(w)[1][1 - a] for w in walls)
        door = (spans[1][0], spans[0][1])                # the gap between the pieces
        assert st.DOOR_WIDTH[0] - 1e-3 <= door[1] - door[0] <= st.DOOR_WIDTH[1] + 1e-3
        assert spans[0][0] < 0 and spans[1][1] > scenes.ROOM   # no way round
        cross = start[1 - a] + (at - start[a]) / (goal[a] - start[a]) * (
            goal[1 - a] - start[1 - a])
        assert cross < door[0] - 0.3 + 1e-3 or cross > door[1] + 0.3 - 1e-3
        assert scenes.base_reachable(d)
        detours += scenes.route_time_lower_bound(d) > 1.05 * scenes.time_lower_bound(d)
    assert detours >= 20


def test_clutter_strews_k_obstacles_round_the_path_nested_in_k():
    from mmdrake.tools import scene_structures as st

    for seed in range(20):
        d10, d20 = (scenes.scene_data(seed, k, "clutter") for k in (10, 20))
        assert d20["obstacles"][:10] == d10["obstacles"] and len(d20["obstacles"]) == 20
        ref = scenes.scene_data(seed, 0)
        assert d20["start"] == ref["start"] and d20["goal"] == ref["goal"]
        area = st.clutter_area([ref["start"]["base_x"], ref["start"]["base_y"]],
                               ref["goal"], scenes.ROOM)
        for ob in d20["obstacles"]:
            assert np.all((area[:, 0] - 1e-4 <= ob["position"][:2])
                          & (ob["position"][:2] <= area[:, 1] + 1e-4))


@pytest.mark.parametrize("family", scenes.CONFINED_FAMILIES)
def test_confined_scenes_build_with_a_free_start(family):
    k = 20 if family == "clutter" else 1
    for seed in range(4):
        built = build_diagram(scenes.make_scene(seed, k, family))
        assert len(built.obstacle_names) == len(scenes.scene_data(seed, k,
                                                                  family)["obstacles"])


def test_feasibility_counts_a_goal_reached_within_the_run_tolerance():
    """Scene 1084 (K = 1): its goal lies just past where the tip can be put exactly
    among the obstacle, but within the run's 2 cm of success: the IK check, a box
    inside that sphere, counts it reachable, and the run reaches it."""
    data = scenes.scene_data(1084, 1, "spheres")
    assert scenes.reachable(data)
    assert run_scenario(scenes.make_scene(1084, 1, "spheres")).status == "reached"
