"""The lean control step computes what the plain one does, bit for bit: MoveRobot
walking the schemas' bundles, the damping in Python floats, the shared plant
context, the optional inputs settled by the wiring, a context cloned mid-run."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.move_robot import MoveRobot
from mmdrake.core.optional_input import optional_inputs
from mmdrake.core.pseudo_wrench import NO_WRENCHES, PseudoWrenches
from mmdrake.core.robot import make_robot_plant
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.session import simulate
from mmdrake.tools import scenes


@pytest.fixture(scope="module")
def robot():
    return make_robot_plant()[1]


def _bundles(robot, rng, sizes):
    bodies = [int(b) for b in robot.plant.GetBodyIndices(robot.instance)]
    out = []
    for n in sizes:
        torque = rng.normal(size=(n, 3)) * (rng.random((n, 1)) < 0.5)
        out.append(PseudoWrenches(
            body=rng.choice(bodies, n), p_BP=rng.normal(scale=0.2, size=(n, 3)),
            force=rng.normal(size=(n, 3)), torque=torque,
            source=[f"w{i}" for i in range(n)], steer=float(rng.normal())))
    return out


def test_move_robot_walking_the_bundles_equals_their_concatenation(robot):
    """Summing the schemas' bundles one by one gives exactly the rates of the
    concatenated bundle (paper 4.2's linear sum), for any mix of bodies."""
    move = MoveRobot(robot, 4)
    rng = np.random.default_rng(3)
    for _ in range(30):
        q = rng.uniform(np.maximum(robot.q_lower, -3), np.minimum(robot.q_upper, 3))
        bundles = _bundles(robot, rng, rng.integers(0, 4, size=4))
        total = PseudoWrenches.concatenate(bundles)
        live = [b for b in bundles if len(b) or b.steer]
        walked, base = move._fold(q, live, sum(b.steer for b in live))
        np.testing.assert_array_equal(walked, move.rate_pseudo_torques(q, total))
        tau = move.generalized_pseudo_forces(q, total)
        np.testing.assert_array_equal(base, tau[[robot.v_index[n] for n in
                                                 ("base_x", "base_y", "steer")]])
        assert np.any(walked != 0)


def test_damping_in_floats_is_numpy_interp():
    rng = np.random.default_rng(1)
    for _ in range(300):
        n = int(rng.integers(1, 5))
        xs, ys = np.sort(rng.uniform(0, 3, n)), rng.uniform(0.1, 20, n)
        if n > 1 and np.any(np.diff(xs) <= 0):
            continue
        f = PiecewiseLinear(xs, ys)
        for d in [*rng.uniform(-0.5, 3.5, 6), *xs, float("nan")]:
            expected = float(np.interp(d, xs, ys))
            assert f(d) == expected or (np.isnan(expected) and np.isnan(f(d)))


def test_shared_kinematics_follows_the_positions(robot):
    kin = robot.kinematics
    assert kin is robot.kinematics
    q = robot.default_positions()
    q[robot.q_index["base_x"]] = 1.5
    kin.set(q)
    tip = robot.tip_frame.CalcPoseInWorld(kin.context).translation().copy()
    q[robot.q_index["base_x"]] = 2.5
    kin.set(q)
    moved = robot.tip_frame.CalcPoseInWorld(kin.context).translation()
    np.testing.assert_allclose(moved - tip, [1.0, 0.0, 0.0], atol=1e-12)


def test_the_wiring_settles_every_optional_input():
    """Each optional input knows whether the diagram connected it: the pilot's
    settings are connected, and without the pilot none is."""
    for pilot, expected in ((True, True), (False, False)):
        s = scenes.make_scene(0, 1, "spheres", {"pilot": {"enabled": pilot}})
        built = build_diagram(s)
        seen = [(name, o.connected) for name, system in built.systems.items()
                for o in optional_inputs(system)]
        assert seen and all(c is not None for _, c in seen)
        gains = [c for name, c in seen if name in ("noise", "avoid_past", "move_to_goal")]
        assert gains and all(c is expected for c in gains)


def test_a_context_clones_mid_run_and_steps_on_the_same():
    """A run's context can be cloned after steps (its bundles and proximity are
    shared, read-only) and the clone goes on exactly as the original."""
    s = scenes.make_scene(1, 3, "spheres")
    built = build_diagram(s)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(0.5)
    clone = simulator.get_context().Clone()
    integrator = built.integrator
    halfway = integrator.GetMyContextFromRoot(clone).get_discrete_state_vector() \
        .CopyToVector()
    simulator.AdvanceTo(1.0)
    expected = integrator.GetMyContextFromRoot(simulator.get_context()) \
        .get_discrete_state_vector().CopyToVector()
    second = Simulator(built.diagram, clone)
    second.AdvanceTo(1.0)
    got = integrator.GetMyContextFromRoot(second.get_context()) \
        .get_discrete_state_vector().CopyToVector()
    np.testing.assert_array_equal(got, expected)
    assert np.linalg.norm(got - halfway) > 0.1  # the robot moved on


def test_the_monitor_ends_the_run_at_the_step_that_decides_it():
    """The run monitor's own event stops the simulator (no Python callback at the
    simulator's other steps): a plain AdvanceTo far past the goal returns at the
    control step where the goal is reached, that step logged last."""
    s = scenes.make_scene(0, 1, "spheres", {"pilot": {"enabled": False}})
    built = build_diagram(s)
    built.monitor.reset()
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    status = simulator.AdvanceTo(s.duration)
    assert built.monitor.status == "reached"
    assert status.reason().name == "kReachedTerminationCondition"
    assert simulator.get_context().get_time() == built.monitor.status_time
    assert built.monitor.rows["t"][-1] == built.monitor.status_time
    assert built.monitor.status_time < s.duration / 2


def test_release_frees_a_run_diagram():
    """A simulated diagram (the plant, SceneGraph, the pilot's systems, the dynamic
    plant's inner diagram) is freed once released; without it pydrake keeps it."""
    import gc
    import weakref

    for overrides in ({}, {"dynamics": {"enabled": True}, "duration": 0.3}):
        kept = []
        for release in (False, True):
            built = build_diagram(scenes.make_scene(2, 3, "spheres", overrides))
            simulate(built)
            alive = weakref.ref(built.diagram), weakref.ref(built.plant)
            if release:
                built.release()
            del built
            gc.collect()
            kept.append([ref() is not None for ref in alive])
        assert kept == [[True, True], [False, False]]


def test_the_pilots_checks_do_not_compute_a_step_twice(monkeypatch):
    """A pilot check without events changes no state (EventStatus.DidNothing), so
    the control step's computation (MoveRobot's pseudo-torques) runs once a step:
    writing the pilot's state back would invalidate everything downstream of it."""
    calls = []
    original = MoveRobot._calc_torques

    def counted(self, context, value):
        calls.append(context.get_time())
        return original(self, context, value)

    monkeypatch.setattr(MoveRobot, "_calc_torques", counted)
    built = build_diagram(scenes.make_scene(5, 5, "floor"))
    result = simulate(built)
    assert built.pilot is not None and result.report["steps"] > 100
    assert len(calls) <= result.report["steps"] + 2


def test_pseudo_wrenches_of_takes_arrays_as_they_are():
    body = np.array([2], dtype=np.int64)
    rows = np.zeros((1, 3))
    w = PseudoWrenches.of(body, rows, np.ones((1, 3)), rows, ("a",), 0.5)
    assert w.body is body and w.force.shape == (1, 3) and w.steer == 0.5
    assert dict(w.steer_by_source) == {} and not w.halt
    assert len(NO_WRENCHES) == 0


def test_a_proximitys_ids_and_rotations_are_read_once_and_shared():
    """The pairs' id values come with the Proximity (or are read once on demand),
    and a limb's rotation is read from the query once however many systems and
    pairs ask: the same values SceneGraph gives."""
    built = build_diagram(scenes.make_scene(15, 5, "floor"))
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    avoid = next(s for s in built.diagram.GetSystems()
                 if type(s).__name__ == "AvoidStaticObstacles")
    for _ in range(300):  # on until the arm is near an obstacle
        simulator.AdvanceTo(simulator.get_context().get_time() + 0.01)
        context = avoid.GetMyContextFromRoot(simulator.get_context())
        prox = avoid.GetOutputPort("proximity").Eval(context)
        if len(prox) >= 2 and prox.self_ids:
            break
    assert len(prox) >= 2 and prox.self_ids
    assert prox.robot_keys() == [g.get_value() for g in prox.robot_id]
    assert prox.obstacle_keys() == [g.get_value() for g in prox.obstacle_id]
    assert prox.self_keys() == [(a.get_value(), b.get_value()) for a, b in prox.self_ids]

    class Counting:
        def __init__(self, query):
            self.query, self.calls = query, 0

        def GetPoseInWorld(self, gid):
            self.calls += 1
            return self.query.GetPoseInWorld(gid)

    query = avoid.GetInputPort("query").Eval(context)
    counting = Counting(query)
    fresh = type(prox)()  # an empty cache: the first read goes to the query
    gid, key = prox.robot_id[0], prox.robot_keys()[0]
    first = fresh.rotation(counting, gid, key)
    again = fresh.rotation(counting, gid, key)
    assert counting.calls == 1 and again is first
    np.testing.assert_array_equal(first.matrix(),
                                  query.GetPoseInWorld(gid).rotation().matrix())


def test_a_pilot_check_computes_its_transition_once(monkeypatch):
    """Drake asks for a check's transition for the events and again for the
    state: the stage machine runs once a check."""
    from mmdrake.pilot import supervisor

    calls = []
    original = supervisor.step

    def counted(state, reading, rules, plans):
        calls.append(reading.time)
        return original(state, reading, rules, plans)

    monkeypatch.setattr(supervisor, "step", counted)
    built = build_diagram(scenes.make_scene(5, 3, "floor"))
    result = simulate(built)
    assert built.pilot is not None and result.report["steps"] > 100
    assert len(calls) > 10 and len(calls) == len(set(calls))
