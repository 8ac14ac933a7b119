"""Schemas and MoveRobot (paper 4.1-4.4): J^T f, damping, limits, steering, repulsion."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from mmdrake.core.damping import PiecewiseLinear
from mmdrake.core.integrator import SynchroDriveIntegrator
from mmdrake.core.move_robot import MoveRobot
from mmdrake.core.pseudo_wrench import PseudoWrenches
from mmdrake.core.robot import (
    BASE_RADIUS,
    RATES,
    arm_reach,
    horizontal_reach,
    make_robot_plant,
)
from mmdrake.core.schemas import waist_detour
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.config import scenario_from_data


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


def _eval_move_robot(robot, q, wrenches, damping, mode="scale"):
    move = MoveRobot(robot, len(wrenches), speed_limits=mode)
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


@pytest.mark.parametrize("mode", ["scale", "clip"])
def test_speed_limits_are_respected(robot, mode):
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = random_q(robot, rng)
        w = random_wrenches(robot, rng)
        w.force *= 100
        w.steer = 50.0
        damping = np.ones(7)
        rates, tau, move = _eval_move_robot(robot, q, [w], damping, mode)
        assert np.all(np.abs(rates) <= robot.rate_limits * (1 + 1e-12))
        if mode == "scale":
            # Drive and arm scaled by one factor: the direction of tau/c is kept.
            raw = (tau / damping)[1:]
            j = np.argmax(np.abs(raw))
            np.testing.assert_allclose(rates[1:], raw * (rates[1:][j] / raw[j]),
                                       rtol=1e-9, atol=1e-15)
            assert np.max(np.abs(rates[1:]) / robot.rate_limits[1:]) == pytest.approx(1.0)


def _built(data, method="paper"):
    """A diagram of the paper's method (or `method`) for the scenario data."""
    data = dict(data)
    data["controller"] = {"method": method, **data.get("controller", {})}
    return build_diagram(scenario_from_data(data, "test"))


def _eval(built, q, port):
    ctx = built.diagram.CreateDefaultContext()
    built.integrator.GetMyMutableContextFromRoot(ctx).get_mutable_discrete_state(
        0).SetFromVector(q)
    system, name = port
    return system.GetOutputPort(name).Eval(system.GetMyContextFromRoot(ctx))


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


def test_steering_torque_turns_the_wheels_toward_the_goal():
    # Goal straight "north" of the base, wheels pointing east: steer positive.
    built = _built({"start": {"base_x": 2.0, "base_y": 1.0, "steer": 0.0},
                    "goal": [2.0, 4.0, 0.5]})
    q = built.start_positions()
    w = _eval(built, q, (built.move_to_goal, "wrenches"))
    assert w.steer == pytest.approx(np.pi / 2)
    rates = _eval(built, q, (built.move_robot, "rates"))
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
    np.testing.assert_array_equal(_eval(near, q, (near.move_robot, "rates")), 0.0)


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
    r_star = horizontal_reach(goal[2]) - 0.05
    for r, expected in ((0.2, 1.0), (r_star - 0.05, 0.5), (r_star + 0.05, 0.0)):
        built = _built({"start": {"base_x": float(2.0 - r), "base_y": 2.0}, "goal": goal},
                       "default")
        w = _eval(built, built.start_positions(), (built.move_to_goal, "wrenches"))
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
                    "controller": {"pilot": {"enabled": False}}}, "default")
    w = _eval(built, built.start_positions(), (built.move_to_goal, "wrenches"))
    turret = [row for row in w if row.source == "unwind" and row.torque[2] > 0]
    assert len(turret) == 1  # +z on the turret (no pilot to gate it: always on)
    tau = built.move_robot.rate_pseudo_torques(built.start_positions(), w)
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
                        "controller": {"avoid_obstacles": {"circulation": c}}},
                       method="default")
        ctx = built.diagram.CreateDefaultContext()
        built.integrator.GetMyMutableContextFromRoot(ctx).get_mutable_discrete_state(
            0).SetFromVector(built.start_positions())
        avoid_ctx = built.avoid.GetMyMutableContextFromRoot(ctx)
        avoid_ctx.get_mutable_discrete_state(0).SetFromVector([1.0])  # a sense chosen
        built.avoid.GetInputPort("circulation_scale").FixValue(avoid_ctx, [scale])
        built.avoid.GetInputPort("repulsion_scale").FixValue(avoid_ctx, [repulsion])
        w = built.avoid.GetOutputPort("wrenches").Eval(avoid_ctx)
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


@pytest.mark.parametrize("steer,wheels_stage", [(0.0, 0.25), (np.pi / 3, 0.125),
                                                (-2 * np.pi / 3, 0.125)])
def test_drive_speeds_split_the_speed_by_stage(robot, steer, wheels_stage):
    """`drive_speeds`: |f| / c, then |f . w| / c with the wheels where they are
    (either way along the line), then after the speed limits, capped at the
    drive's limit: a force of 0.5 along x with drive damping 2 asks for 0.25 m/s,
    wheels 60 degrees off it get half of that, and a force of 5 is capped."""
    q = robot.default_positions()
    q[robot.q_index["steer"]] = steer
    move = MoveRobot(robot, 1, steering="force")
    ctx = move.CreateDefaultContext()
    move.GetInputPort("position").FixValue(ctx, q)
    move.GetInputPort("damping").FixValue(ctx, np.full(7, 2.0))
    move.GetInputPort("wrenches_0").FixValue(ctx, _base_force(robot, 0.0, 0.5))
    speeds = move.GetOutputPort("drive_speeds").Eval(ctx)
    assert speeds == pytest.approx([0.25, wheels_stage, wheels_stage, wheels_stage])
    assert abs(move.GetOutputPort("rates").Eval(ctx)[1]) == pytest.approx(speeds[3])
    move.GetInputPort("wrenches_0").FixValue(ctx, _base_force(robot, 0.0, 5.0))
    top = robot.rate_limits[1]
    speeds = move.GetOutputPort("drive_speeds").Eval(ctx)
    assert speeds[0] == pytest.approx(top)
    assert speeds[1] == pytest.approx(min(top, 2.5 * abs(np.cos(steer))))


@pytest.mark.parametrize("first,second", [(0.3, 0.302), (np.pi / 2 - 0.001,
                                                          -np.pi / 2 + 0.001)])
def test_steering_feedforward_adds_the_rate_of_the_force_line(robot, first, second):
    """Steering rate = k * (line - steer) / c + ff * (line - last line) / period,
    the line's change folded: a line at pi/2 - 0.001 then at -pi/2 + 0.001 turned by
    0.002 rad, not by pi."""
    q = robot.default_positions()
    q[robot.q_index["steer"]] = first  # the wheels on the first line
    rates = {}
    for ff in (0.0, 1.0):
        move = MoveRobot(robot, 1, steering="force", force_steer_gain=2.0,
                         steer_feedforward=ff, period=0.01)
        ctx = move.CreateDefaultContext()
        move.GetInputPort("position").FixValue(ctx, q)
        move.GetInputPort("damping").FixValue(ctx, np.ones(7))
        move.GetInputPort("wrenches_0").FixValue(ctx, _base_force(robot, first))
        if ff:
            ctx.SetDiscreteState(move.EvalUniquePeriodicDiscreteUpdate(ctx).value())
        move.GetInputPort("wrenches_0").FixValue(ctx, _base_force(robot, second))
        rates[ff] = move.GetOutputPort("rates").Eval(ctx)[0]
    assert rates[0.0] == pytest.approx(2.0 * 0.002, rel=1e-6)
    assert rates[1.0] - rates[0.0] == pytest.approx(0.002 / 0.01, rel=1e-9)


class _TurningForce(LeafSystem):
    """A base pseudo-force whose direction turns at `rate` (rad/s)."""

    def __init__(self, robot, rate):
        super().__init__()
        self._robot, self._rate = robot, rate
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()),
            lambda ctx, out: out.set_value(_base_force(robot, rate * ctx.get_time())))


def _wheel_lag(robot, ff, rate=0.5, duration=2.0):
    """How far the wheels trail a turning force after `duration` (rad)."""
    builder = DiagramBuilder()
    force = builder.AddSystem(_TurningForce(robot, rate))
    move = builder.AddSystem(MoveRobot(robot, 1, steering="force", force_steer_gain=2.0,
                                       steer_feedforward=ff, period=0.01))
    integrator = builder.AddSystem(SynchroDriveIntegrator(robot, 0.01))
    damping = builder.AddSystem(ConstantVectorSource(np.ones(7)))
    builder.Connect(force.get_output_port(), move.GetInputPort("wrenches_0"))
    builder.Connect(damping.get_output_port(), move.GetInputPort("damping"))
    builder.Connect(integrator.GetOutputPort("position"), move.GetInputPort("position"))
    builder.Connect(move.GetOutputPort("rates"), integrator.GetInputPort("rates"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    q = integrator.GetOutputPort("position").Eval(
        integrator.GetMyContextFromRoot(simulator.get_context()))
    return rate * duration - q[robot.q_index["steer"]]


def test_steering_feedforward_keeps_the_wheels_on_a_turning_force(robot):
    """Proportional steering trails a force turning at w by w * c / k (0.25 rad
    here); with the feed-forward the wheels keep within a step or two of it."""
    assert _wheel_lag(robot, 0.0) == pytest.approx(0.5 / 2.0, rel=0.05)
    assert abs(_wheel_lag(robot, 1.0)) < 0.5 * 0.01 * 3


def test_a_commanded_base_replaces_the_base_rates_and_leaves_the_arm_to_the_schemas(robot):
    """With `base_command` on, the steering rate and the drive speed are the
    command's (then limited), whatever the base's pseudo-force; the arm's rates are
    still tau / c. Off (third entry 0), the rates are those without the input."""
    q = robot.default_positions()
    wrenches = PseudoWrenches.concatenate([
        _base_force(robot, 0.3, 0.8),
        PseudoWrenches(body=[robot.tip_body], p_BP=robot.p_BTip.reshape(1, 3),
                       force=[[0.2, -0.4, 0.3]], torque=np.zeros((1, 3)))])
    plain = MoveRobot(robot, 1, steering="force")
    commanded = MoveRobot(robot, 1, steering="force", base_command=True)
    rates = {}
    for name, move, command in (("plain", plain, None),
                                ("off", commanded, [0.9, -0.7, 0.0]),
                                ("on", commanded, [0.9, -0.7, 1.0]),
                                ("fast", commanded, [5.0, 3.0, 1.0])):
        ctx = move.CreateDefaultContext()
        move.GetInputPort("position").FixValue(ctx, q)
        move.GetInputPort("damping").FixValue(ctx, np.full(7, 2.0))
        move.GetInputPort("wrenches_0").FixValue(ctx, wrenches)
        if command is not None:
            move.GetInputPort("base_command").FixValue(ctx, command)
        rates[name] = move.GetOutputPort("rates").Eval(ctx)
    assert np.array_equal(rates["off"], rates["plain"])
    assert rates["on"][:2] == pytest.approx([0.9, -0.7])
    assert rates["on"][2:] == pytest.approx(rates["plain"][2:])
    limits = robot.rate_limits
    assert rates["fast"][0] == pytest.approx(limits[0])  # steering clipped on its own
    assert rates["fast"][1] == pytest.approx(limits[1])  # drive and arm scaled together
    assert rates["fast"][2:] == pytest.approx(rates["plain"][2:] * limits[1] / 3.0)
