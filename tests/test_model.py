"""The robot model against the paper (section 3, 5.1) and the published figures."""

import numpy as np
import pytest
from pydrake.geometry import Cylinder, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint

from mmdrake.core.robot import (
    ARM_JOINTS,
    JOINTS,
    L4,
    L5,
    L6,
    SHOULDER_HEIGHT,
    STEER_RATE_LIMIT,
    RobotModel,
    add_robot,
    make_robot_plant,
)


@pytest.fixture(scope="module")
def model():
    plant, robot = make_robot_plant()
    return plant, robot, plant.CreateDefaultContext()


def paper_tip(q, robot):
    """The paper's printed end-effector x (section 3), and y, z of the same chain."""
    x, y = q[robot.q_index["base_x"]], q[robot.q_index["base_y"]]
    q3, q4, q5, q6 = (q[robot.q_index[n]] for n in ("waist", "shoulder", "elbow",
                                                    "wrist_tilt"))
    r = L4 * np.sin(q4) + L5 * np.sin(q4 + q5) + L6 * np.sin(q4 + q5 + q6)
    return np.array([
        x + L4 * np.cos(q3) * np.sin(q4) + L5 * np.cos(q3) * np.sin(q4 + q5)
        + L6 * np.cos(q3) * np.sin(q4 + q5 + q6),
        y + np.sin(q3) * r,
        SHOULDER_HEIGHT + L4 * np.cos(q4) + L5 * np.cos(q4 + q5)
        + L6 * np.cos(q4 + q5 + q6)])


def test_forward_kinematics_matches_paper_equation(model):
    plant, robot, context = model
    rng = np.random.default_rng(1993)
    lo = np.maximum(robot.q_lower, -5.0)
    hi = np.minimum(robot.q_upper, 5.0)
    worst = 0.0
    for _ in range(500):
        q = rng.uniform(lo, hi)
        plant.SetPositions(context, q)
        tip = robot.tip_frame.CalcPoseInWorld(context).translation()
        worst = max(worst, np.abs(tip - paper_tip(q, robot)).max())
    assert worst < 1e-12


def test_arm_straight_up_at_zero(model):
    plant, robot, context = model
    plant.SetPositions(context, robot.default_positions())
    tip = robot.tip_frame.CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(tip, [0, 0, SHOULDER_HEIGHT + L4 + L5 + L6], atol=1e-12)
    assert np.isclose(L4 + L5 + L6, 0.66, atol=0.001)  # the A251's 26 in reach


def test_every_joint_named_with_limits(model):
    plant, robot, _ = model
    assert robot.nq == len(JOINTS) == 8
    for name in ("base_x", "base_y"):
        assert isinstance(plant.GetJointByName(name), PrismaticJoint)
    for name in ("steer",) + ARM_JOINTS:
        assert isinstance(plant.GetJointByName(name), RevoluteJoint)
    vmax = plant.GetVelocityUpperLimits()
    expected = {"steer": np.radians(75), "waist": np.radians(210),
                "shoulder": np.radians(210), "elbow": np.radians(210),
                "wrist_tilt": np.radians(675), "wrist_twist": np.radians(1350)}
    for name, v in expected.items():
        assert vmax[robot.v_index[name]] == pytest.approx(v, rel=2e-3), name
    assert robot.rate_limits[1] == pytest.approx(1.22)  # 4 ft/s
    assert robot.rate_limits[0] == STEER_RATE_LIMIT  # the steering bound's constant
    for name in ARM_JOINTS:
        i = robot.q_index[name]
        assert -np.pi - 1e-3 <= robot.q_lower[i] < 0 < robot.q_upper[i] <= np.pi + 1e-3
    assert np.isinf(robot.q_lower[robot.q_index["steer"]])
    assert plant.HasFrameNamed("gripper_tip")
    assert np.isclose(plant.CalcTotalMass(plant.CreateDefaultContext(),
                                          [robot.instance]) - 80.0 - 1.0, 17.0)


def test_collision_geometry_for_every_limb_and_the_base():
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = add_robot(plant)
    plant.Finalize()
    robot = RobotModel(plant, instance)
    inspector = scene_graph.model_inspector()
    geoms = robot.collision_geometries(inspector)
    names = {g.name for g in geoms.values()}
    assert {"limb_base", "limb_turret", "limb_upper_arm", "limb_forearm",
            "limb_gripper"} <= names
    assert {"joint_waist", "joint_shoulder", "joint_elbow", "joint_wrist"} <= names
    base = next(g for g, i in geoms.items() if i.name == "limb_base")
    shape = inspector.GetShape(base)
    assert isinstance(shape, Cylinder)
    assert shape.radius() == pytest.approx(0.343) and shape.length() == pytest.approx(0.61)
    # Every body that moves with the arm has a collision shape.
    bodies = {i.body for i in geoms.values()}
    for name in ("base", "turret", "upper_arm", "forearm", "wrist", "gripper"):
        assert int(plant.GetBodyByName(name).index()) in bodies
    # The wheel-heading cube is visual only.
    wheels = plant.GetBodyByName("wheels")
    assert not plant.GetCollisionGeometriesForBody(wheels)
    assert plant.GetVisualGeometriesForBody(wheels)


def test_low_goals_cannot_be_reached_without_touching_the_base():
    """MIN_CONTACT_FREE_GOAL_HEIGHT: below it every sampled arm pose that puts the
    tip there has the wrist or gripper in the base; just above it some pose is free."""
    from mmdrake.core.robot import MIN_CONTACT_FREE_GOAL_HEIGHT
    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.loading import scenario_from_data

    built = build_diagram(scenario_from_data({"start": {"base_x": 2.5, "base_y": 2.5}},
                                             "reach"))
    robot = built.robot
    context = built.diagram.CreateDefaultContext()
    state = built.integrator.GetMyMutableContextFromRoot(context)
    sg_context = built.scene_graph.GetMyContextFromRoot(context)
    plant_context = built.plant.CreateDefaultContext()
    rng = np.random.default_rng(445)
    q = built.start_positions()
    low_free, high_free, low_seen = 0, 0, 0
    for _ in range(20000):
        q[robot.q_index["shoulder"]] = rng.uniform(1.2, robot.q_upper[robot.q_index[
            "shoulder"]])
        q[robot.q_index["elbow"]] = rng.uniform(-0.3, 1.4)
        q[robot.q_index["wrist_tilt"]] = rng.uniform(-0.5, 1.92)
        built.plant.SetPositions(plant_context, q)
        z = robot.tip_frame.CalcPoseInWorld(plant_context).translation()[2]
        low = z < MIN_CONTACT_FREE_GOAL_HEIGHT - 0.01
        high = MIN_CONTACT_FREE_GOAL_HEIGHT + 0.015 < z < 0.49
        if not (low or high):
            continue
        state.get_mutable_discrete_state(0).SetFromVector(q)
        query = built.scene_graph.get_query_output_port().Eval(sg_context)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(0.2)
        free = min((p.distance for p in pairs), default=1.0) > 0.0
        low_seen += low
        low_free += low and free
        high_free += high and free
    assert low_seen > 800
    assert low_free == 0
    assert high_free > 0
