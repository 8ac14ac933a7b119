"""Schemas, MoveRobot (paper 4.1-4.4) and the rate chain after it: J^T f, damping,
limits, steering, repulsion, and the extensions that reshape the rates."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import ConstantVectorSource

from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.integrator import SynchroDriveIntegrator
from mmdrake.core.move_robot import MoveRobot, SpeedLimits
from mmdrake.core.pseudo_wrench import PseudoWrenches
from mmdrake.core.robot import (
    BASE_RADIUS,
    RATES,
    arm_reach,
    horizontal_reach,
    make_robot_plant,
)
from mmdrake.extensions.force_steering import FEEDFORWARD, ForceSteering
from mmdrake.extensions.standoff import SLACK
from mmdrake.extensions.unwind import waist_detour
from mmdrake.pilot.commanded_base import CommandedBase
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data


@pytest.fixture(scope="module")
def robot():
    return make_robot_plant()[1]


def random_q(robot, rng):
    return rng.uniform(np.maximum(robot.q_lower, -3), np.minimum(robot.q_upper, 3))


def random_wrenches(robot, rng, n=6):
    bodies = [int(b) for b in robot.plant.GetBodyIndices(robot.instance)]
    return PseudoWrenches(
        body=rng.choice(bodies, n), p_BP=rng.normal(scale=0.2, size=(n, 3)),
        force=rng.normal(size=(n, 3)), torque=rng.normal(size=(n, 3)),
        source=[f"w{i}" for i in range(n)])


def virtual_work_fd(robot, q, wrenches, eps=1e-6):
    """tau_i = dW/dq_i: the work of the wrenches along a small move of joint i."""
    plant = robot.plant
    ctx = plant.CreateDefaultContext()
    tau = np.zeros(robot.nv)
    for i in range(robot.nq):
        poses = []
        for sign in (+1, -1):
            qq = q.copy()
            qq[i] += sign * eps
            plant.SetPositions(ctx, qq)
            poses.append([plant.get_body(BodyIndex(int(b))).EvalPoseInWorld(ctx)
                          for b in wrenches.body])
        for k, w in enumerate(wrenches):
            Xp, Xm = poses[0][k], poses[1][k]
            dp = (Xp.multiply(w.p_BP) - Xm.multiply(w.p_BP)) / (2 * eps)
            dR = Xp.rotation().multiply(Xm.rotation().inverse()).matrix()
            dtheta = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0],
                               dR[1, 0] - dR[0, 1]]) / 2 / (2 * eps)
            tau[i] += w.force @ dp + w.torque @ dtheta
    return tau


def test_jacobian_transpose_matches_finite_difference_virtual_work(robot):
    move = MoveRobot(robot, 1)
    rng = np.random.default_rng(3)
    for _ in range(25):
        q = random_q(robot, rng)
        w = random_wrenches(robot, rng)
        np.testing.assert_allclose(move.generalized_pseudo_forces(q, w),
                                   virtual_work_fd(robot, q, w), atol=1e-7)


def test_base_share_maps_onto_the_synchro_drive(robot):
    move = MoveRobot(robot, 1)
    q = robot.default_positions()
    q[robot.q_index["steer"]] = 0.4
    w = PseudoWrenches(body=[robot.base_body], p_BP=[[0, 0, 0.3]], force=[[2.0, 1.0, 5.0]],
                       torque=[[0, 0, 3.0]], steer=0.25)
    tau = move.rate_pseudo_torques(q, w)
    assert tau[1] == pytest.approx(2.0 * np.cos(0.4) + 1.0 * np.sin(0.4))  # drive
    assert tau[0] == pytest.approx(0.25)  # steering: the schema's, summed
    np.testing.assert_allclose(tau[2:], 0.0, atol=1e-12)  # no arm torque from the base


def _eval_move_robot(robot, q, wrenches, damping):
    move = MoveRobot(robot, len(wrenches))
    ctx = move.CreateDefaultContext()
    move.GetInputPort("position").FixValue(ctx, q)
    move.GetInputPort("damping").FixValue(ctx, damping)
    for i, w in enumerate(wrenches):
        move.GetInputPort(f"wrenches_{i}").FixValue(ctx, w)
    return (move.GetOutputPort("rates").Eval(ctx),
            move.GetOutputPort("pseudo_torques").Eval(ctx), move)


def test_rates_are_pseudo_torques_over_damping_and_schemas_sum(robot):
    rng = np.random.default_rng(5)
    q = random_q(robot, rng)
    a, b = random_wrenches(robot, rng, 3), random_wrenches(robot, rng, 2)
    for w in (a, b):
        w.force *= 0.01
        w.torque *= 0.01
    damping = rng.uniform(0.5, 4.0, size=7)
    rates, tau, _ = _eval_move_robot(robot, q, [a, b], damping)
    np.testing.assert_allclose(rates, tau / damping, rtol=1e-12)
    _, tau_a, _ = _eval_move_robot(robot, q, [a], damping)
    _, tau_b, _ = _eval_move_robot(robot, q, [b], damping)
    np.testing.assert_allclose(tau, tau_a + tau_b, atol=1e-12)  # linear sum (4.2)


def _eval_rates(system, rates, **inputs):
    """A rate-chain system's `rates` output for the `rates` in (and other inputs)."""
    ctx = system.CreateDefaultContext()
    system.GetInputPort("rates").FixValue(ctx, rates)
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(ctx, value)
    return system.GetOutputPort("rates").Eval(ctx)


def test_speed_limits_are_respected(robot):
    limits = SpeedLimits(robot)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = random_q(robot, rng)
        w = random_wrenches(robot, rng)
        w.force *= 100
        w.steer = 50.0
        damping = np.ones(7)
        raw_rates, tau, move = _eval_move_robot(robot, q, [w], damping)
        rates = _eval_rates(limits, raw_rates)
        np.testing.assert_array_equal(limits.limit(raw_rates), rates)
        assert np.all(np.abs(rates) <= robot.rate_limits * (1 + 1e-12))
        # Drive and arm scaled by one factor: the direction of tau/c is kept.
        raw = (tau / damping)[1:]
        j = np.argmax(np.abs(raw))
        np.testing.assert_allclose(rates[1:], raw * (rates[1:][j] / raw[j]),
                                   rtol=1e-9, atol=1e-15)
        assert np.max(np.abs(rates[1:]) / robot.rate_limits[1:]) == pytest.approx(1.0)


def _built(data, method="paper"):
    """A diagram of the paper's method (or `method`) for the scenario data."""
    return build_diagram(scenario_from_data({"method": method, **data}, "test"))


def _eval(built, q, port):
    """An output port's value with the robot at q: `port` a (system, port name)
    or an OutputPort (for example `built.rates`, the rates the integrator gets)."""
    ctx = built.diagram.CreateDefaultContext()
    built.integrator.GetMyMutableContextFromRoot(ctx).get_mutable_discrete_state(
        0).SetFromVector(q)
    if isinstance(port, OutputPort):
        system, port = port.get_system(), port
    else:
        system, name = port
        port = system.GetOutputPort(name)
    return port.Eval(system.GetMyContextFromRoot(ctx))


def test_zero_gain_schemas_contribute_nothing():
    ob = {"name": "s", "shape": {"__tag__": "Sphere", "radius": 0.2},
          "position": [1.0 + BASE_RADIUS + 0.3, 4.2, 0.4]}
    built = _built({"obstacles": [ob], "start": {"base_x": 1.0},
                    "controller": {"move_to_goal": {"gain": 0.0, "steer_gain": 0.0},
                                   "avoid_obstacles": {"gain": 0.0, "steer_gain": 0.0}}})
    q = built.start_positions()
    goal = _eval(built, q, (built.move_to_goal, "wrenches"))
    assert np.all(goal.force == 0) and goal.steer == 0
    avoid = _eval(built, q, (built.avoid, "wrenches"))
    assert len(avoid) == 0 and avoid.steer == 0
    # The same obstacle, with gain, is in range: the zero above is the gain's doing.
    live = _built({"obstacles": [ob], "start": {"base_x": 1.0}})
    assert len(_eval(live, q, (live.avoid, "wrenches"))) > 0
    np.testing.assert_array_equal(_eval(built, q, (built.move_robot, "rates")), 0.0)
    np.testing.assert_array_equal(_eval(built, q, built.rates), 0.0)


def test_steering_torque_turns_the_wheels_toward_the_goal():
    # Goal straight "north" of the base, wheels pointing east: steer positive.
    built = _built({"start": {"base_x": 2.0, "base_y": 1.0, "steer": 0.0},
                    "goal": [2.0, 4.0, 0.5]})
    q = built.start_positions()
    w = _eval(built, q, (built.move_to_goal, "wrenches"))
    assert w.steer == pytest.approx(np.pi / 2)
    rates = _eval(built, q, built.rates)
    assert rates[RATES.index("steer")] > 0
    q[built.robot.q_index["steer"]] = 2.5  # past the goal's line: turn back
    assert _eval(built, q, (built.move_to_goal, "wrenches")).steer < 0


def test_goal_reached_halts_the_robot():
    built = _built({})
    q = built.start_positions()
    plant = built.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    tip = built.robot.tip_frame.CalcPoseInWorld(ctx).translation()
    near = _built({"goal": (tip + [0.01, 0, 0]).tolist()})
    w = _eval(near, q, (near.move_to_goal, "wrenches"))
    assert w.halt
    np.testing.assert_array_equal(_eval(near, q, near.rates), 0.0)


def test_repulsion_uses_signed_distance_and_pushes_away():
    gap = 0.1
    ob = {"name": "ball", "shape": {"__tag__": "Sphere", "radius": 0.2},
          "position": [1.0 + BASE_RADIUS + gap + 0.2, 4.2, 0.3]}
    built = _built({"obstacles": [ob], "start": {"base_x": 1.0, "steer": 0.5}})
    q = built.start_positions()
    clearance = _eval(built, q, (built.avoid, "clearance"))[0]
    assert clearance == pytest.approx(gap, abs=1e-6)
    w = _eval(built, q, (built.avoid, "wrenches"))
    assert set(w.source) == {"obstacle:ball"}
    base = w.body == built.robot.base_body
    assert base.any()
    f = w.force[base][0]
    assert f[0] < 0 and abs(f[1]) < 1e-9  # straight away from the ball (-x)
    # Linear profile: gain * (S - d) / (S - R), S the threshold, R the margin.
    a = built.scenario.controller.avoid_obstacles
    expected = a.gain * (a.influence - gap) / (a.influence - a.margin)
    assert np.linalg.norm(f) == pytest.approx(expected, rel=1e-6)
    assert w.steer > 0  # wheels at 0.5 rad turn toward pi, away from the ball
    tau = _eval(built, q, (built.move_robot, "pseudo_torques"))
    assert tau[RATES.index("drive")] < 0  # pushes the base back along its wheels


def test_limb_repulsion_is_a_force_and_torque_on_the_limbs_joint():
    built0 = _built({})
    q = built0.start_positions()
    q[built0.robot.q_index["shoulder"]] = 1.2  # upper arm leaning forward
    plant = built0.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    X = plant.GetBodyByName("forearm").EvalPoseInWorld(ctx)
    mid = X.multiply([0.127, 0.0, 0.0])
    up = X.rotation().multiply([0.0, 1.0, 0.0])
    ob = {"name": "ball", "shape": {"__tag__": "Sphere", "radius": 0.05},
          "position": (mid + up * (0.045 + 0.05 + 0.08)).tolist()}
    built = _built({"obstacles": [ob], "start": {"shoulder": 1.2}})
    w = _eval(built, q, (built.avoid, "wrenches"))
    forearm = int(plant.GetBodyByName("forearm").index())
    limb = [k for k in range(len(w)) if w.body[k] == forearm
            and np.allclose(w.p_BP[k], 0)]
    assert limb, "no limb wrench on the forearm"
    k = limb[0]
    assert w.force[k] @ up < 0  # pushed away from the ball
    assert np.linalg.norm(w.torque[k]) > 0  # and twisted about its joint
    # Force + torque at the joint = the same force at the closest point (J^T f).
    move = built.move_robot
    at_joint = PseudoWrenches(body=[forearm], p_BP=[[0, 0, 0]], force=[w.force[k]],
                              torque=[w.torque[k]])
    lever = np.cross(X.translation() - mid, w.force[k])
    assert np.linalg.norm(w.torque[k] + lever) < 0.02 * np.linalg.norm(w.torque[k])
    at_point = PseudoWrenches(body=[forearm], p_BP=[[0.127, 0, 0]], force=[w.force[k]],
                              torque=[[0, 0, 0]])
    np.testing.assert_allclose(move.generalized_pseudo_forces(q, at_joint),
                               move.generalized_pseudo_forces(q, at_point), atol=0.02)


def test_piecewise_linear_damping():
    f = PiecewiseLinear([0.5, 2.0], [10.0, 1.0])
    assert f(0.0) == 10.0 and f(5.0) == 1.0 and f(1.25) == pytest.approx(5.5)
    assert PiecewiseLinear([], [3.0])(7.0) == 3.0
    for bad in (([0.5, 0.5], [1, 2]), ([1.0], [0.0]), ([0.1, 0.2], [1.0])):
        with pytest.raises(ValueError):
            PiecewiseLinear(*bad)



def test_standoff_pushes_a_crowding_base_out_to_the_arms_reach():
    """Near a low goal the base is pushed straight away, with the documented ramp,
    and left alone once it is as far as the reach less the slack."""
    goal = [2.0, 2.0, 0.5]
    assert SLACK == 0.05
    r_star = horizontal_reach(goal[2]) - SLACK
    for r, expected in ((0.2, 1.0), (r_star - 0.05, 0.5), (r_star + 0.05, 0.0)):
        built = _built({"start": {"base_x": float(2.0 - r), "base_y": 2.0}, "goal": goal},
                       "default")
        # Its own system, whose wrenches follow move-to-goal's into MoveRobot.
        standoff = built.systems["standoff"]
        assert built.schemas.index(standoff) == built.schemas.index(built.move_to_goal) + 1
        w = _eval(built, built.start_positions(), (standoff, "wrenches"))
        rows = [row for row in w if row.source == "standoff"]
        if expected == 0.0:
            assert not rows
            continue
        (row,) = rows
        assert row.body == built.robot.base_body
        np.testing.assert_allclose(row.force, [-expected, 0.0, 0.0], atol=1e-9)


def test_waist_detour_turns_the_long_way_only_across_the_blind_sector(robot):
    limit = 3.054
    assert waist_detour(-2.9, 2.9, limit) == 1.0    # short way crosses +-pi
    assert waist_detour(2.9, -2.9, limit) == -1.0
    assert waist_detour(0.5, 2.0, limit) == 0.0     # the short way is open
    assert waist_detour(-2.9, -2.0, limit) == 0.0
    assert waist_detour(3.0, np.pi, limit) == 0.0   # as near as the limit allows
    # The shoulder leaning back points the arm opposite to the waist: a goal at
    # bearing -0.5 is then reached with the waist at -0.5 - pi, past the limit,
    # so from -3.0 the waist goes the long way (+); leaning forward it is open.
    assert waist_detour(-3.0, -0.5, limit, reach=-0.4) == 1.0
    assert waist_detour(-3.0, -0.5, limit, reach=0.4) == 0.0
    assert waist_detour(2.6, -0.5, limit, reach=-0.4) == 0.0  # already there
    # Nearly upright the arm keeps the waist's direction: no flip at reach 0.
    assert waist_detour(-3.0, -0.5, limit, reach=-0.01) == 0.0
    # arm_reach is the tip's distance along the waist's direction (FK).
    ctx = robot.plant.CreateDefaultContext()
    q = np.zeros(robot.nq)
    for shoulder, elbow, tilt in ((0.5, 0.3, 0.2), (-0.1, 1.2, 0.3), (-1.6, -0.8, 0.1)):
        q[[robot.q_index[n] for n in ("shoulder", "elbow", "wrist_tilt")]] = (
            shoulder, elbow, tilt)
        robot.plant.SetPositions(ctx, q)
        tip = robot.tip_frame.CalcPoseInWorld(ctx).translation()
        assert arm_reach(shoulder, elbow, tilt) == pytest.approx(tip[0], abs=1e-12)
    built = _built({"start": {"base_x": 2.5, "base_y": 2.5, "waist": -2.9,
                              "shoulder": 0.8},
                    "goal": [2.5 + 0.5 * float(np.cos(2.9)), 2.5 + 0.5 * float(np.sin(2.9)),
                             0.8],
                    "pilot": {"enabled": False}}, "default")
    q = built.start_positions()
    unwind = _eval(built, q, (built.systems["unwind"], "wrenches"))
    turret = [row for row in unwind if row.source == "unwind" and row.torque[2] > 0]
    assert len(turret) == 1  # +z on the turret (no pilot to gate it: always on)
    # With the tip's pull (and the standoff's push) it follows in the sum.
    w = PseudoWrenches.concatenate([
        _eval(built, q, (built.systems[name], "wrenches"))
        for name in ("move_to_goal", "standoff", "unwind")])
    assert "goal" in w.source
    tau = built.move_robot.rate_pseudo_torques(q, w)
    assert tau[RATES.index("waist")] > 0  # the long way, despite the tip's pull


def test_circulation_zero_is_off_with_the_pilot_on_until_it_follows_a_boundary():
    """`circulation: 0` switches the tangential field off under the default method
    (the pilot drives its scale input); the pilot's boundary following (scale > 1)
    still turns it on, at that scale; the final approach's repulsion scale scales
    it too."""
    ob = {"name": "ball", "shape": {"__tag__": "Sphere", "radius": 0.2},
          "position": [1.0 + BASE_RADIUS + 0.1 + 0.2, 4.2, 0.3]}

    def circulation(c, scale, repulsion=1.0):
        built = _built({"obstacles": [ob], "start": {"base_x": 1.0},
                        "extensions": {"circulation": c}}, method="default")
        circ = built.systems["circulation"]  # there with the pilot, even at 0
        ctx = built.diagram.CreateDefaultContext()
        built.integrator.GetMyMutableContextFromRoot(ctx).get_mutable_discrete_state(
            0).SetFromVector(built.start_positions())
        circ_ctx = circ.GetMyMutableContextFromRoot(ctx)
        circ_ctx.get_mutable_discrete_state(0).SetFromVector([1.0])  # a sense chosen
        circ.GetInputPort("circulation_scale").FixValue(circ_ctx, [scale])
        circ.GetInputPort("repulsion_scale").FixValue(circ_ctx, [repulsion])
        w = circ.GetOutputPort("wrenches").Eval(circ_ctx)
        rows = [i for i, s in enumerate(w.source) if s == "circulation"]
        return np.linalg.norm(w.force[rows[0]]) if rows else 0.0

    assert circulation(0.0, 1.0) == 0.0
    on = circulation(1.0, 1.0)
    # The pilot's final approach scales the repulsion, and the circulation with it.
    assert circulation(1.0, 1.0, repulsion=0.1) == pytest.approx(0.1 * on)
    assert on > 0.0
    assert circulation(0.0, 3.0) == pytest.approx(3.0 * on)
    assert circulation(1.0, 3.0) == pytest.approx(3.0 * on)


def test_the_shared_empty_bundle_cannot_be_changed_and_sums_to_nothing():
    """Schemas with nothing to say share one empty bundle; it must stay empty."""
    from mmdrake.core.pseudo_wrench import NO_WRENCHES

    assert len(NO_WRENCHES) == 0 and NO_WRENCHES.steer == 0.0 and not NO_WRENCHES.halt
    for rows in (NO_WRENCHES.body, NO_WRENCHES.p_BP, NO_WRENCHES.force,
                 NO_WRENCHES.torque):
        with pytest.raises(ValueError):
            rows[...] = 1
    with pytest.raises(AttributeError):
        NO_WRENCHES.source.append("x")
    with pytest.raises(TypeError):
        NO_WRENCHES.steer_by_source["x"] = 1.0
    with pytest.raises(ValueError):  # rows without bodies are still an error
        PseudoWrenches(force=[[1.0, 0.0, 0.0]])
    w = PseudoWrenches(body=[1], p_BP=[[0, 0, 0]], force=[[1, 2, 3]],
                       torque=[[0, 0, 0]], source=["a"], steer=0.5)
    total = PseudoWrenches.concatenate([NO_WRENCHES, w, PseudoWrenches()])
    assert total is w
    assert len(PseudoWrenches.concatenate([NO_WRENCHES, PseudoWrenches()])) == 0


def _base_force(robot, angle, magnitude=0.1):
    return PseudoWrenches(body=[robot.base_body], p_BP=[[0.0, 0.0, 0.0]],
                          force=[[magnitude * np.cos(angle), magnitude * np.sin(angle),
                                  0.0]], torque=[[0.0, 0.0, 0.0]])


class _BaseForce(LeafSystem):
    """A user schema: a constant pseudo-force on the base along +x."""

    def __init__(self, robot, magnitude):
        super().__init__()
        wrenches = _base_force(robot, 0.0, magnitude)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()),
            lambda ctx, out: out.set_value(wrenches))


def _first_logged_row(steer, magnitude):
    """The run monitor's first row (q_0 and what is commanded from it) for a
    diagram whose only pseudo-force is `magnitude` on the base along x, with force
    steering, damping 2 on every rate, and the wheels at `steer`."""
    data = {"start": {"steer": float(steer)}, "pilot": {"enabled": False},
            "controller": {"move_to_goal": {"gain": 0.0, "steer_gain": 0.0},
                           "damping": {name: {"values": [2.0]} for name in RATES}},
            "extensions": {"standoff": 0.0, "unwind": 0.0, "joint_limits": 0.0,
                           "avoid_self": 0.0}}
    built = build_diagram(scenario_from_data({"method": "default", **data}, "test"),
                          extra_schemas=[lambda bc: _BaseForce(bc.robot, magnitude)])
    assert "force_steering" in built.systems
    simulator = Simulator(built.diagram)
    simulator.Initialize()  # publishes the first row, at t = 0
    traj = built.monitor.trajectory()
    assert len(traj["t"]) == 1
    return traj["drive_speeds"][0], traj["rates"][0]


@pytest.mark.parametrize("steer,wheels_stage", [(0.0, 0.25), (np.pi / 3, 0.125),
                                                (-2 * np.pi / 3, 0.125)])
def test_drive_speeds_split_the_speed_by_stage(robot, steer, wheels_stage):
    """`drive_speeds`: |f| / c, then |f . w| / c with the wheels where they are
    (either way along the line), then after the speed limits, capped at the
    drive's limit: a force of 0.5 along x with drive damping 2 asks for 0.25 m/s,
    wheels 60 degrees off it get half of that, and a force of 5 is capped."""
    speeds, rates = _first_logged_row(steer, 0.5)
    assert speeds == pytest.approx([0.25, wheels_stage, wheels_stage, wheels_stage])
    assert abs(rates[1]) == pytest.approx(speeds[3])
    top = robot.rate_limits[1]
    speeds, _ = _first_logged_row(steer, 5.0)
    assert speeds[0] == pytest.approx(top)
    assert speeds[1] == pytest.approx(min(top, 2.5 * abs(np.cos(steer))))


def _move_robot_outputs(robot, q, wrenches, damping):
    """MoveRobot's rates and base pseudo-forces for one bundle of wrenches."""
    move = MoveRobot(robot, 1)
    ctx = move.CreateDefaultContext()
    move.GetInputPort("position").FixValue(ctx, q)
    move.GetInputPort("damping").FixValue(ctx, damping)
    move.GetInputPort("wrenches_0").FixValue(ctx, wrenches)
    return (move.GetOutputPort("rates").Eval(ctx),
            move.GetOutputPort("base_pseudo_forces").Eval(ctx))


def _force_steered(robot, q, wrenches, damping, **kwargs):
    """ForceSteering's rates after MoveRobot's, for one bundle of wrenches."""
    rates, base = _move_robot_outputs(robot, q, wrenches, damping)
    return _eval_rates(ForceSteering(robot, **{"gain": 2.0, "period": 0.01, **kwargs}),
                       rates, position=q, damping=damping, base_pseudo_forces=base)


@pytest.mark.parametrize("first,second", [(0.3, 0.302), (np.pi / 2 - 0.001,
                                                          -np.pi / 2 + 0.001)])
def test_steering_feedforward_adds_the_rate_of_the_force_line(robot, first, second):
    """Steering rate = k * (line - steer) / c + ff * (line - last line) / period,
    the line's change folded: a line at pi/2 - 0.001 then at -pi/2 + 0.001 turned by
    0.002 rad, not by pi."""
    assert FEEDFORWARD == 1.0
    q = robot.default_positions()
    q[robot.q_index["steer"]] = first  # the wheels on the first line
    damping = np.ones(7)
    rates = {}
    for ff in (0.0, FEEDFORWARD):
        steering = ForceSteering(robot, gain=2.0, feedforward=ff, period=0.01)
        ctx = steering.CreateDefaultContext()
        for name, value in (("position", q), ("damping", damping)):
            steering.GetInputPort(name).FixValue(ctx, value)
        for angle in (first, second):
            move_rates, base = _move_robot_outputs(robot, q, _base_force(robot, angle),
                                                   damping)
            steering.GetInputPort("rates").FixValue(ctx, move_rates)
            steering.GetInputPort("base_pseudo_forces").FixValue(ctx, base)
            if ff and angle == first:
                ctx.SetDiscreteState(
                    steering.EvalUniquePeriodicDiscreteUpdate(ctx).value())
        rates[ff] = steering.GetOutputPort("rates").Eval(ctx)[0]
    assert rates[0.0] == pytest.approx(2.0 * 0.002, rel=1e-6)
    assert rates[FEEDFORWARD] - rates[0.0] == pytest.approx(0.002 / 0.01, rel=1e-9)


class _TurningForce(LeafSystem):
    """A base pseudo-force whose direction turns at `rate` (rad/s)."""

    def __init__(self, robot, rate):
        super().__init__()
        self._robot, self._rate = robot, rate
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()),
            lambda ctx, out: out.set_value(_base_force(robot, rate * ctx.get_time())))


def _wheel_lag(robot, ff, rate=0.5, duration=2.0):
    """How far the wheels trail a turning force after `duration` (rad): MoveRobot,
    force steering and the speed limits, as the diagram chains them."""
    builder = DiagramBuilder()
    force = builder.AddSystem(_TurningForce(robot, rate))
    move = builder.AddSystem(MoveRobot(robot, 1))
    steering = builder.AddSystem(ForceSteering(robot, gain=2.0, feedforward=ff,
                                               period=0.01))
    limits = builder.AddSystem(SpeedLimits(robot))
    integrator = builder.AddSystem(SynchroDriveIntegrator(robot, 0.01))
    damping = builder.AddSystem(ConstantVectorSource(np.ones(7)))
    position = integrator.GetOutputPort("position")
    builder.Connect(force.get_output_port(), move.GetInputPort("wrenches_0"))
    for system in (move, steering):
        builder.Connect(damping.get_output_port(), system.GetInputPort("damping"))
        builder.Connect(position, system.GetInputPort("position"))
    builder.Connect(move.GetOutputPort("rates"), steering.GetInputPort("rates"))
    builder.Connect(move.GetOutputPort("base_pseudo_forces"),
                    steering.GetInputPort("base_pseudo_forces"))
    builder.Connect(steering.GetOutputPort("rates"), limits.GetInputPort("rates"))
    builder.Connect(limits.GetOutputPort("rates"), integrator.GetInputPort("rates"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    q = position.Eval(integrator.GetMyContextFromRoot(simulator.get_context()))
    return rate * duration - q[robot.q_index["steer"]]


def test_steering_feedforward_keeps_the_wheels_on_a_turning_force(robot):
    """Proportional steering trails a force turning at w by w * c / k (0.25 rad
    here); with the feed-forward the wheels keep within a step or two of it."""
    assert _wheel_lag(robot, 0.0) == pytest.approx(0.5 / 2.0, rel=0.05)
    assert abs(_wheel_lag(robot, FEEDFORWARD)) < 0.5 * 0.01 * 3


def test_a_commanded_base_replaces_the_base_rates_and_leaves_the_arm_to_the_schemas(robot):
    """With `base_command` on, the steering rate and the drive speed are the
    command's (then limited), whatever the base's pseudo-force; the arm's rates are
    still tau / c. Off (third entry 0), the rates are those without the command."""
    q = robot.default_positions()
    wrenches = PseudoWrenches.concatenate([
        _base_force(robot, 0.3, 0.8),
        PseudoWrenches(body=[robot.tip_body], p_BP=robot.p_BTip.reshape(1, 3),
                       force=[[0.2, -0.4, 0.3]], torque=np.zeros((1, 3)))])
    steered = _force_steered(robot, q, wrenches, np.full(7, 2.0))
    limits, commanded = SpeedLimits(robot), CommandedBase()
    rates = {"plain": _eval_rates(limits, steered)}
    for name, command in (("off", [0.9, -0.7, 0.0]), ("on", [0.9, -0.7, 1.0]),
                          ("fast", [5.0, 3.0, 1.0])):
        rates[name] = _eval_rates(limits, _eval_rates(commanded, steered,
                                                      base_command=command))
    assert np.array_equal(rates["off"], rates["plain"])
    assert rates["on"][:2] == pytest.approx([0.9, -0.7])
    assert rates["on"][2:] == pytest.approx(rates["plain"][2:])
    limits = robot.rate_limits
    assert rates["fast"][0] == pytest.approx(limits[0])  # steering clipped on its own
    assert rates["fast"][1] == pytest.approx(limits[1])  # drive and arm scaled together
    assert rates["fast"][2:] == pytest.approx(rates["plain"][2:] * limits[1] / 3.0)
