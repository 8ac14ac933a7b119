"""Dynamic mode (issue 20; paper 4, step 5 with torques): the plant holds the arm
against gravity, tracks the commanded rates, runs the paper's four runs within
their effort limits, touches obstacles with real contact forces, and a heavy
payload makes the pilot pick late-preshaping damping."""

import copy
import json

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from mmdrake.core.robot import RATES, make_robot_plant
from mmdrake.pilot.damping_choice import HEAVY_PAYLOAD, choose_damping, fast_damping
from mmdrake.sim import config as sc
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.dynamics import GRAVITY, DynamicRobot
from mmdrake.sim.loading import load_scenario, scenario_from_data
from mmdrake.sim.session import run_scenario
from mmdrake.tools import cli
from tests.conftest import PAPER, ROOT
from tests.test_port_blocks import _block

ARM_LINKS = ("upper_arm", "forearm", "wrist", "gripper", "payload")
# The arm stretched out level (shoulder at 90 degrees), the worst pose for gravity.
LEVEL = {"base_x": 2.0, "base_y": 2.0, "waist": 0.3, "shoulder": np.pi / 2}


def standalone(rates, start: dict, payload=0.0, obstacles=()):
    """A DynamicRobot alone under constant commanded rates: (robot, simulator)."""
    s = sc.Scenario(obstacles=list(obstacles))
    s.dynamics = sc.DynamicsConfig(enabled=True, payload=payload)
    q0 = make_robot_plant()[1].positions_from_dict(start)
    builder = DiagramBuilder()
    robot = builder.AddSystem(DynamicRobot(s, q0))
    source = builder.AddSystem(ConstantVectorSource(np.asarray(rates, dtype=float)))
    builder.Connect(source.get_output_port(), robot.get_input_port())
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    return robot, simulator


def tip(robot, simulator):
    context = robot.plant.GetMyContextFromRoot(simulator.get_context())
    return robot.robot.tip_frame.CalcPoseInWorld(context).translation().copy()


def shoulder_mgr(plant, context) -> float:
    """sum m g r over the links the shoulder carries, r the horizontal distance of
    each link's centre of mass from the shoulder axis (N m)."""
    p_S = plant.GetBodyByName("upper_arm").EvalPoseInWorld(context).translation()
    total = 0.0
    for name in ARM_LINKS:
        if not plant.HasBodyNamed(name):
            continue
        body = plant.GetBodyByName(name)
        p_com = body.CalcCenterOfMassInBodyFrame(context)
        p = body.EvalPoseInWorld(context).multiply(p_com)
        total += body.get_mass(context) * GRAVITY * np.hypot(*(p - p_S)[:2])
    return total


@pytest.mark.parametrize("payload", [0.0, 1.0])
def test_zero_rates_hold_the_stretched_arm_against_gravity(payload):
    """Drift under 1 mm in 5 s, the shoulder giving m g r (32.5 N m for the arm, 6.2
    N m more for 1 kg in the gripper), within its 46 N m."""
    robot, simulator = standalone(np.zeros(len(RATES)), LEVEL, payload)
    before = tip(robot, simulator)
    simulator.AdvanceTo(5.0)
    assert np.linalg.norm(tip(robot, simulator) - before) < 1e-3
    plant = robot.plant
    context = plant.GetMyContextFromRoot(simulator.get_context())
    shoulder = robot.joint_names.index("shoulder")
    effort = robot.applied_efforts(robot.trajectory(simulator.get_context()))[-1]
    assert abs(abs(effort[shoulder]) - shoulder_mgr(plant, context)) < 0.01
    assert abs(effort[shoulder]) < robot.effort_limits[shoulder]
    assert abs(effort[shoulder]) == pytest.approx(32.5 + 6.2 * payload, abs=0.2)


def test_free_space_tracking_errors_settle():
    """Constant rates on every joint: after 0.5 s the arm's and the steering's
    velocity errors are below 1e-4 rad/s; the base's below 5 mm/s, the lag of a
    drive whose direction turns (v w / kd = 0.3 x 0.2 / 20 = 3 mm/s)."""
    rates = np.array([0.2, 0.3, 0.5, 0.3, -0.3, 0.5, 1.0])
    robot, simulator = standalone(rates, {"base_x": 2.0, "base_y": 2.0, "shoulder": 0.3,
                                          "elbow": 0.3, "wrist_tilt": 0.3})
    simulator.AdvanceTo(1.0)
    traj = robot.trajectory(simulator.get_context())
    nu = len(robot.joint_names)
    error = np.abs(traj["plant_log"][2 * nu:, traj["plant_t"] >= 0.5]).max(axis=1)
    for name, e in zip(robot.joint_names, error, strict=True):
        assert e < (5e-3 if name.startswith("base_") else 1e-4), (name, e)
    early = np.abs(traj["plant_log"][2 * nu:, traj["plant_t"] < 0.02]).max()
    assert early > 0.1  # the start from rest is a real transient


def test_an_obstacle_stops_the_base_with_contact_forces():
    """Driven at a box, the base stops at it (point contact), the force peaks
    reported by the pair's names."""
    box = sc.Obstacle(name="wall", shape=sc.Box(size=[0.2, 2.0, 1.0]),
                      position=[2.6, 2.0, 0.5])
    rates = np.zeros(len(RATES))
    rates[RATES.index("drive")] = 0.5
    robot, simulator = standalone(rates, {"base_x": 2.0, "base_y": 2.0}, obstacles=[box])
    simulator.AdvanceTo(2.0)
    context = robot.plant.GetMyContextFromRoot(simulator.get_context())
    base_x = robot.plant.GetPositions(context)[robot.robot.q_index["base_x"]]
    face = 2.5 - 0.343  # the box's near face minus the base's radius
    assert face - 0.01 < base_x < face + 0.01
    peaks = robot.contacts.summary()
    assert peaks and peaks[0]["between"] == ["limb_base", "wall"]
    assert peaks[0]["force"] > 100.0  # the drive pushes with its traction


@pytest.fixture(scope="module")
def paper_dynamic():
    """Each paper run kinematic and dynamic: {fig: (kinematic, dynamic)}."""
    out = {}
    for key, path in PAPER.items():
        s = load_scenario(path)
        kinematic = run_scenario(copy.deepcopy(s))
        s.dynamics.enabled = True
        out[key] = (kinematic, run_scenario(s))
    return out


@pytest.mark.parametrize("key", sorted(PAPER))
def test_paper_runs_reach_in_dynamic_mode_within_their_limits(paper_dynamic, key):
    """Within 25 % of the kinematic time; the applied efforts within the limits;
    the arm's asks beyond a limit only in the start from rest (under 50 ms); no
    contact."""
    kinematic, dynamic = paper_dynamic[key]
    assert dynamic.status == "reached"
    assert dynamic.report["time_to_goal"] <= 1.25 * kinematic.report["time_to_goal"]
    d = dynamic.report["dynamics"]
    for name, limit in d["effort_limits"].items():
        assert d["peak_efforts"][name] <= limit + 1e-9, name
        if not name.startswith("base_"):
            assert d["time_at_limit"][name] < 0.05, name
    # The start from rest asks the base for more than its traction: the plant clips.
    assert d["peak_asked_efforts"]["base_x"] > d["effort_limits"]["base_x"]
    assert d["peak_efforts"]["base_x"] == pytest.approx(d["effort_limits"]["base_x"])
    assert d["contact_force_peaks"] == []
    json.dumps(dynamic.report)  # JSON-ready


@pytest.mark.parametrize("key", sorted(PAPER))
def test_shoulder_effort_is_what_gravity_demands(paper_dynamic, key):
    """After the start from rest (0.1 s), the shoulder's peak effort is within
    -20 %/+30 % of m g r of the arm's links at the run's worst pose."""
    _, dynamic = paper_dynamic[key]
    robot = dynamic.built.integrator
    plant, context = robot.plant, robot.plant.CreateDefaultContext()
    worst = 0.0
    for q in dynamic.trajectory["q"]:
        plant.SetPositions(context, q)
        worst = max(worst, shoulder_mgr(plant, context))
    t = dynamic.trajectory["plant_t"]
    shoulder = robot.applied_efforts(dynamic.trajectory)[t > 0.1,
                                                         robot.joint_names.index("shoulder")]
    assert 0.8 * worst < np.abs(shoulder).max() < 1.3 * worst


def _with_payload(path, damping_from=None, payload=1.0):
    s = load_scenario(path)
    if damping_from is not None:
        s.controller.damping = load_scenario(damping_from).controller.damping
    s.dynamics.enabled, s.dynamics.payload = True, payload
    return run_scenario(s).report


def test_figure2_damping_with_a_payload_against_constant_damping():
    """The paper's claim (4.4), measured with 1 kg in the gripper. Among figure 6's
    obstacles figure 2's damping (figure 7's) needs less integrated shoulder effort
    than constant damping; on the open floor of figure 4 its mean shoulder effort is
    lower but it takes longer, so its integral is not (the README's table)."""
    fig7 = PAPER["fig7"]
    constant = _with_payload(PAPER["fig6"])
    figure2 = _with_payload(PAPER["fig6"], damping_from=fig7)
    assert constant["status"] == figure2["status"] == "reached"

    def shoulder(report):
        return report["dynamics"]["integrated_effort"]["shoulder"]

    assert shoulder(figure2) < shoulder(constant)
    open_constant = _with_payload(PAPER["fig4"])
    open_figure2 = _with_payload(PAPER["fig4"], damping_from=fig7)
    assert (shoulder(open_figure2) / open_figure2["time_to_goal"]
            < shoulder(open_constant) / open_constant["time_to_goal"])
    assert open_figure2["time_to_goal"] > open_constant["time_to_goal"]


def test_the_pilot_picks_late_preshaping_damping_for_a_heavy_payload():
    light, why_light = choose_damping(None, HEAVY_PAYLOAD / 2)
    heavy, why_heavy = choose_damping(None, HEAVY_PAYLOAD)
    assert "fast damping" in why_light and "late-preshaping" in why_heavy
    far, near = 2.0, 0.3
    assert heavy["shoulder"](far) > 5 * light["shoulder"](far)  # the arm stays in
    assert heavy["shoulder"](near) == light["shoulder"](near)
    s = load_scenario(ROOT / "scenarios" / "pilot_timed.yaml")
    s.dynamics.payload = 1.0
    built = build_diagram(s)
    context = built.diagram.CreateDefaultContext()
    events = built.pilot.events(built.pilot.GetMyContextFromRoot(context))
    assert events[0].action == "damping" and "1 kg payload is heavy" in events[0].reason


def test_late_preshaping_spends_less_shoulder_effort_on_the_pilot_run():
    """With 1 kg in dynamic mode the pilot's late-preshaping choice reaches
    pilot_timed without an escape, in no more time and with less integrated
    shoulder effort than its fast damping given explicitly (paper 4.4: no
    Frankenstein walk when lifting a heavy object)."""
    s = load_scenario(ROOT / "scenarios" / "pilot_timed.yaml")
    s.dynamics.enabled, s.dynamics.payload = True, 1.0
    fast = copy.deepcopy(s)
    fast.controller.damping = sc.DampingConfig(**{
        name: sc.DampingFunction(f.distances.tolist() if f.values.size > 1 else [],
                                 f.values.tolist())
        for name, f in fast_damping().items()})
    late, quick = run_scenario(s), run_scenario(fast)
    assert late.status == quick.status == "reached"
    assert [e["action"] for e in late.report["pilot_events"]] == [
        "damping", "route", "route done"]
    assert late.report["time_to_goal"] <= quick.report["time_to_goal"]
    effort = [r.report["dynamics"]["integrated_effort"]["shoulder"] for r in (late, quick)]
    assert effort[0] < 0.8 * effort[1]


def test_a_dynamic_run_is_deterministic():
    s = load_scenario(PAPER["fig5"])
    s.dynamics.enabled, s.duration = True, 1.5
    a, b = run_scenario(copy.deepcopy(s)), run_scenario(s)
    assert np.array_equal(a.trajectory["q"], b.trajectory["q"])
    assert np.array_equal(a.trajectory["plant_log"], b.trajectory["plant_log"])


def test_payload_adds_its_gravity_at_the_gripper():
    """The payload's generalized gravity force is -J^T m g at its point, at random
    poses (the plant against its own Jacobian)."""
    rng = np.random.default_rng(3)
    light, _ = standalone(np.zeros(7), {}, 0.0)
    heavy, _ = standalone(np.zeros(7), {}, 1.5)
    for _ in range(20):
        q = rng.uniform(light.robot.q_lower.clip(-3), light.robot.q_upper.clip(max=3))
        contexts = []
        for r in (light, heavy):
            c = r.plant.CreateDefaultContext()
            r.plant.SetPositions(c, q)
            contexts.append(c)
        plant, c = heavy.plant, contexts[1]
        frame = plant.GetBodyByName("payload").body_frame()
        J = plant.CalcJacobianTranslationalVelocity(
            c, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(),
            plant.world_frame())
        expected = J.T @ np.array([0.0, 0.0, -1.5 * GRAVITY])
        difference = (plant.CalcGravityGeneralizedForces(c)
                      - light.plant.CalcGravityGeneralizedForces(contexts[0]))
        assert np.allclose(difference, expected, atol=1e-9)


@pytest.mark.parametrize("field,value,problem", [
    ("time_step", 0.003, "divide the control period"),
    ("time_step", 0.02, "half the control period"),
    ("payload", -1.0, "must be in [0, 2] kg"),
    ("payload", 5.0, "must be in [0, 2] kg"),
])
def test_bad_dynamics_values_are_one_line_errors(field, value, problem):
    with pytest.raises(sc.ScenarioError) as e:
        scenario_from_data({"dynamics": {"enabled": True, field: value}}, "x.yaml")
    assert e.value.field == f"dynamics.{field}" and problem in e.value.problem
    assert "\n" not in str(e.value)


def test_the_dynamic_systems_document_their_ports():
    s = load_scenario(PAPER["fig5"])
    s.dynamics.enabled = True
    robot = build_diagram(s).integrator
    systems = [robot] + [robot.GetSubsystemByName(n) for n in
                         ("plant_sampler", "rate_reference", "contact_meter")]
    for system in systems:
        block = _block(type(system).__doc__)
        assert block["input_ports"] == [system.get_input_port(i).get_name()
                                        for i in range(system.num_input_ports())]
        assert block["output_ports"] == [system.get_output_port(i).get_name()
                                         for i in range(system.num_output_ports())]


def test_run_dynamics_writes_the_dynamics_report(tmp_path, capsys):
    out = tmp_path / "fig4"
    assert cli.main(["run", "fig4_no_obstacles", "--dynamics", "--duration", "2",
                     "--out", str(out), "--no-html", "--no-svg", "-q"]) == 0
    report = json.loads((out / "report.json").read_text())
    d = report["dynamics"]
    assert set(d["peak_efforts"]) == {"base_x", "base_y", "steer", "waist", "shoulder",
                                      "elbow", "wrist_tilt", "wrist_twist"}
    assert d["plant_steps"] == 2000 and d["contact_model"].startswith("point")
    assert (out / "time_plots.png").exists()


def test_bench_dynamics_runs_the_dynamic_variant_beside_the_default(tmp_path, capsys):
    assert cli.main(["bench", "--only", "suite", "--scenes", "1", "--k", "0",
                     "--dynamics", "--workers", "1", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "report.json").read_text())["suite"]["summary"]
    assert [r["variant"] for r in rows] == ["default", "dynamics"]
    assert all(r["errors"] == 0 for r in rows)


def test_bench_speed_times_the_paper_runs_in_dynamic_mode_too():
    from mmdrake.resources import shipped_scenarios
    from mmdrake.tools.bench.report import targets
    from mmdrake.tools.bench.speed import sim_speed

    rows = sim_speed([shipped_scenarios()["fig5_one_obstacle"]], repeats=1,
                     recording=False, dynamic=True)
    (row,) = rows
    assert row["status"] == row["dynamic_status"] == "reached"
    assert row["dynamic_rtf"] > 0
    # The dynamic run is the same task: its time within the 25 %.
    assert abs(row["dynamic_simulated_s"] / row["simulated_s"] - 1.0) < 0.25
    (target,) = [t for t in targets({"sim_speed": rows}) if "dynamic mode" in t["target"]]
    assert target["measured"] == f"{row['dynamic_rtf']:.1f}x"
