"""Sensed mode's second sonar ring, at bumper height (issue 21): what it sees beside
the base that the paper's ring, at the base's upper part, misses."""

import math

import numpy as np
import pytest

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.perception import obstacle_map, sonar
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data
from mmdrake.sim.session import run_scenario

N = sonar.SENSORS


def _scenario(obstacles, start=(1.0, 1.5), steer=0.0, goal=(4.5, 1.5, 0.7)):
    data = dict(name="low", method="default", duration=8.0, seed=0,
                start=dict(base_x=start[0], base_y=start[1], steer=steer),
                goal=list(goal), room=dict(size=[6.0, 3.0]), obstacles=obstacles,
                perception=dict(source="sensors"))
    return scenario_from_data(data, source="test")


def _stool(x, y):
    """A cylinder 0.30 m tall: its top below the upper ring's cone near the base."""
    return dict(name="stool", position=[x, y, 0.15],
                shape={"__tag__": "Cylinder", "radius": 0.23, "length": 0.3})


def _scan(built, base_xy):
    ring = built.systems["sonar_ring"]
    inspector = built.scene_graph.model_inspector()
    poses = [inspector.GetPoseInFrame(g) for g in built.obstacle_names]
    return ring.scan(base_xy, [(X.rotation().matrix(), X.translation()) for X in poses])


def test_the_rings_fire_every_sensor_once_a_cycle_a_quarter_turn_apart():
    assert sonar.HEIGHTS == (sonar.SONAR_HEIGHT, sonar.BUMPER_HEIGHT)
    per_ring = N // sonar.FIRED_TOGETHER
    fired = [sonar.firing(k) for k in range(per_ring)]
    assert sorted(i for f in fired for i in f) == list(range(sonar.RINGS * N))
    bearings, heights = sonar.sensor_bearings(), sonar.sensor_heights()
    for f in fired:
        upper, lower = f[:sonar.FIRED_TOGETHER], f[sonar.FIRED_TOGETHER:]
        assert set(heights[upper]) == {sonar.SONAR_HEIGHT}
        assert set(heights[lower]) == {sonar.BUMPER_HEIGHT}
        turn = (bearings[lower[0]] - bearings[upper[0]]) % math.pi
        assert turn == pytest.approx(math.pi / 2)
    assert sonar.firing(per_ring) == sonar.firing(0)


@pytest.mark.parametrize("obstacle", [
    _stool(1.0, 2.3),
    dict(name="ball", position=[1.0, 2.15, 0.29], shape={"__tag__": "Sphere",
                                                        "radius": 0.11}),
])
def test_the_bumper_ring_echoes_a_low_obstacle_beside_the_base_the_upper_misses(obstacle):
    built = build_diagram(_scenario([obstacle]))
    scan = _scan(built, (1.0, 1.5))
    n = sonar.RINGS * N
    assert np.all(np.isinf(scan[:N]))  # the paper's ring: no echo at all
    lower = scan[N:n]
    echoed = np.flatnonzero(np.isfinite(lower))
    assert len(echoed) and np.all(scan[n + N + echoed] == 0)
    # The sensor facing it (bearing 90 deg) reads its near side's range.
    facing = int(np.argmin(np.abs(sonar.bearings() - math.pi / 2)))
    assert facing in echoed
    gap = obstacle["position"][1] - 1.5 - BASE_RADIUS - obstacle["shape"]["radius"]
    assert lower[facing] == pytest.approx(gap, abs=0.03)


def test_a_low_cylinder_beside_the_path_is_passed_without_touching_it():
    """The wheels start turned away (the heading cameras look aside), the stool
    0.4 m off the straight line: with the upper ring alone the base drove into it."""
    result = run_scenario(_scenario([_stool(1.9, 1.1)], steer=2.8))
    r = result.report
    assert r["status"] == "reached", r["failure"]
    assert r["min_clearance"] > 0.02
    assert r["perception"]["sensed_obstacles"] == ["stool"]


def _readings(ranges: dict, base_xy=(0.0, 0.0)) -> np.ndarray:
    """A `readings` vector: the given sensors' ranges, the others no echo."""
    n = sonar.RINGS * N
    out = np.concatenate([np.full(n, np.inf), np.full(n, -1.0),
                          np.full(n, base_xy[0]), np.full(n, base_xy[1])])
    for i, r in ranges.items():
        out[i] = r
    return out


def test_an_echo_a_neighbour_read_nearer_is_put_at_the_cones_edge_toward_it():
    i = N + 3  # the bumper ring's sensor at 45 deg
    edge = (sonar.BEAM_WIDTH - obstacle_map.SECTOR) / 2
    alone = _readings({i: 0.6})
    assert obstacle_map._shift(alone, i, 0.6) == 0.0
    assert obstacle_map._shift(_readings({i: 0.6, i + 1: 0.5}), i, 0.6) == \
        pytest.approx(edge)
    assert obstacle_map._shift(_readings({i: 0.6, i - 1: 0.5}), i, 0.6) == \
        pytest.approx(-edge)
    # Within the noise, or farther: the same surface seen on the axis.
    assert obstacle_map._shift(_readings({i: 0.6, i + 1: 0.59, i - 1: 0.9}), i, 0.6) == 0.0
    # A neighbour's range read from where the base was before, 0.2 m back along
    # that neighbour's bearing: 0.75 then, 0.55 from here, so nearer.
    b = sonar.sensor_bearings()[i + 1]
    older = _readings({i: 0.6, i + 1: 0.75})
    assert obstacle_map._shift(older, i, 0.6) == 0.0
    older[2 * sonar.RINGS * N + i + 1] = -0.2 * math.cos(b)
    older[3 * sonar.RINGS * N + i + 1] = -0.2 * math.sin(b)
    assert obstacle_map._shift(older, i, 0.6) == pytest.approx(edge)
    # Sensors of the other ring are not neighbours.
    assert obstacle_map._shift(_readings({i: 0.6, 3: 0.3, 4: 0.3}), i, 0.6) == 0.0



def test_the_rings_readings_cast_at_once_are_each_firings_alone():
    """The ring records where the base and each moving obstacle are at each firing
    and casts the last firings' rays at once when it reports (the step before the
    map reads it): the readings of firing each sensor alone at its time, from
    where the base was then."""
    from pydrake.systems.analysis import Simulator

    from mmdrake.perception.raycast import primitive
    from mmdrake.sim.obstacle_motion import drake_shape
    data = dict(name="sensed_ring", duration=3.0, seed=4,
                start=dict(base_x=1.0, base_y=1.0), goal=[3.6, 1.2, 0.6],
                room=dict(size=[5.0, 3.0]), perception=dict(source="sensors"),
                obstacles=[dict(name="crate", position=[2.2, 1.9, 0.4],
                                shape={"__tag__": "Box", "size": [0.4, 0.6, 0.8]}),
                           dict(name="walker", position=[2.0, 0.2, 0.5],
                                velocity=[0.0, 0.3, 0.0],
                                shape={"__tag__": "Cylinder", "radius": 0.2,
                                       "length": 1.0})])
    built = build_diagram(scenario_from_data(data, source="test"))
    built.monitor.reset()
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(0.625)  # the report of firing 61 (the map reads at 62) made
    ring = built.systems["sonar_ring"]
    got = ring.GetOutputPort("readings").Eval(ring.GetMyContextFromRoot(
        simulator.get_context()))
    log = built.monitor.trajectory()
    q_index = built.robot.q_index
    prims = [primitive(drake_shape(ob.shape)) for ob in built.scenario.obstacles]
    n = sonar.RINGS * sonar.SENSORS
    period = built.scenario.control_period
    logged = {int(round(t / period)): q for t, q in zip(log["t"], log["q"], strict=True)}
    every, step = obstacle_map.sonar_schedule(period)
    done = 60 + step  # the last report: with firing 60 + step - 1, of the 12 before
    assert ring.GetMyContextFromRoot(simulator.get_context()).get_discrete_state(0)[0] == 63
    fired = set()
    for k in range(done - sonar.SonarRing.SLOTS, done):
        t = k * period
        xy = (logged[k][q_index["base_x"]], logged[k][q_index["base_y"]])
        shapes = [(prim, np.eye(3), np.add(ob.position, np.multiply(ob.velocity or 0.0, t)))
                  for prim, ob in zip(prims, built.scenario.obstacles, strict=True)]
        noise = np.random.default_rng((built.scenario.seed, k)).standard_normal(
            len(sonar.firing(k)))
        alone = [sonar.readings(shapes, xy, [sonar.sensor_bearings()[i]], [noise[j]],
                                heights=[sonar.sensor_heights()[i]])[0]
                 for j, i in enumerate(sonar.firing(k))]
        for i, (r, which) in zip(sonar.firing(k), alone, strict=True):
            fired.add(i)
            assert got[i] == pytest.approx(r, abs=1e-9) or (r == got[i] == math.inf)
            assert got[n + i] == which
            assert (got[2 * n + i], got[3 * n + i]) == xy
    assert len(fired) == n
    assert np.isfinite(got[:n]).any()
