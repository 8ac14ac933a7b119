"""The robot model: the MRV-2 base and A251 arm as one kinematic chain (paper 3, 5.1).

Loads `models/mrv2_a251.urdf` through Drake's Parser (`package://mmdrake/...`) and
gathers, once, everything the controller needs by name: joint position indices,
limits, the gripper tip frame and which collision geometry is a limb (cylindrical
field) or a joint (spherical field).
"""

from __future__ import annotations

import dataclasses
import math
import os
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

MODEL_URL = "package://mmdrake/mrv2_a251.urdf"

# Joint names in the order the plant's positions use them (looked up by name).
JOINTS = ("base_x", "base_y", "steer", "waist", "shoulder", "elbow",
          "wrist_tilt", "wrist_twist")
ARM_JOINTS = ("waist", "shoulder", "elbow", "wrist_tilt", "wrist_twist")
# The commanded rates: steering rate, drive speed along the wheels, five arm rates.
RATES = ("steer", "drive") + ARM_JOINTS

# Published figures (paper 5.1): steering 75 deg/s, drive 4 ft/s.
DRIVE_SPEED_LIMIT = 1.22          # m/s
STEER_RATE_LIMIT = 1.309          # rad/s (the model's steering limit)
BASE_RADIUS = 0.343               # m, 27 in across
BASE_HEIGHT = 0.61                # m, 2 ft
SHOULDER_HEIGHT = 0.864           # m above the floor: base top + 0.254 m
L4, L5, L6 = 0.254, 0.254, 0.152  # upper arm, forearm, wrist-tilt axis to tip (m)
REACH = L4 + L5 + L6              # 0.66 m, the paper's 26 in
TIP_FRAME = "gripper_tip"

# Below this height no pose of the arm puts the gripper tip without the wrist or the
# gripper touching the base (measured by sampling 60,000 arm poses: the best
# self-clearance is -3 mm at 0.44 m, +6 mm at 0.45 m, +27 mm at 0.47 m). Goals lower
# than this are unreachable without self-contact; tests/test_model.py re-checks it.
MIN_CONTACT_FREE_GOAL_HEIGHT = 0.445  # m

# The robot's own pairs of collision shapes that the tasks bring together: the arm's
# far links reaching down beside the base. Adjacent links, and pairs that stay 0.1-0.3
# m apart in most poses (the elbow and the turret, the upper arm and the base), are
# left out: SceneGraph would compute them at every step for nothing (measured:
# 13 pairs cost about 100 us of the control step).
def arm_reach(shoulder: float, elbow: float, wrist_tilt: float) -> float:
    """The tip's signed horizontal distance from the waist axis along the waist's
    direction (m): negative when the arm leans back over the top, pointing the
    opposite way to the waist (the paper's chain, 3.1: the links L4, L5, L6 in the
    waist's vertical plane)."""
    return (L4 * math.sin(shoulder) + L5 * math.sin(shoulder + elbow)
            + L6 * math.sin(shoulder + elbow + wrist_tilt))


def fold_line_angle(angle):
    """An angle between two lines, in [-pi/2, pi/2) (scalars or arrays): a
    synchro-drive drives both ways along its wheels."""
    return (angle + math.pi / 2) % math.pi - math.pi / 2


def horizontal_reach(z: float) -> float:
    """How far from the base axis the gripper tip can reach at height z (m): the
    arm stretched from the shoulder, on the base axis (paper 5.1's 26 in)."""
    dz = z - SHOULDER_HEIGHT
    return math.sqrt(max(REACH * REACH - dz * dz, 0.0))


SELF_PAIRS = (
    (("limb_forearm", "limb_gripper", "joint_wrist"), ("limb_base",)),
)


def models_dir() -> Path:
    """The package's folder of `package.xml` and the model files, or $MMDRAKE_MODELS.

    Found through importlib.resources, so a clone, an editable install and an
    installed wheel read the same files."""
    env = os.environ.get("MMDRAKE_MODELS")
    if env:
        return Path(env)
    folder = resources.files("mmdrake") / "models"
    if not isinstance(folder, Path):
        raise RuntimeError(f"mmdrake/models: the package is not installed as files "
                           f"({folder}); install it unzipped")
    return folder


def make_parser(plant: MultibodyPlant) -> Parser:
    """A Parser that resolves `package://mmdrake/...` to `models/`."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    return parser


def add_robot(plant: MultibodyPlant) -> ModelInstanceIndex:
    """Adds the MRV-2 + A251 model to an unfinalized plant."""
    (instance,) = make_parser(plant).AddModels(url=MODEL_URL)
    return instance


@dataclasses.dataclass(frozen=True)
class GeometryInfo:
    """What a robot collision geometry stands for, resolved once at construction.

    kind: "limb" (cylindrical field about a limb's axis) or "joint" (spherical field
    about a joint), from the geometry's name in the model file.
    body: index of the body it is attached to.
    X_BG: its pose in the body frame, p_BG its translation (cached for the control
    step); p_GBo: the body origin (the limb's joint) in the geometry frame.
    """

    name: str
    kind: str
    body: int
    X_BG: object
    p_GBo: np.ndarray
    p_BG: np.ndarray


class RobotModel:
    """Name-resolved facts about the robot in a finalized plant."""

    def __init__(self, plant: MultibodyPlant, instance: ModelInstanceIndex):
        self.plant = plant
        self.instance = instance
        self.q_index = {n: plant.GetJointByName(n, instance).position_start()
                        for n in JOINTS}
        self.v_index = {n: plant.GetJointByName(n, instance).velocity_start()
                        for n in JOINTS}
        self.arm_q = np.array([self.q_index[n] for n in ARM_JOINTS])
        self.arm_v = np.array([self.v_index[n] for n in ARM_JOINTS])
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.q_lower = plant.GetPositionLowerLimits()
        self.q_upper = plant.GetPositionUpperLimits()
        vmax = plant.GetVelocityUpperLimits()
        self.rate_limits = np.array(
            [vmax[self.v_index["steer"]], DRIVE_SPEED_LIMIT]
            + [vmax[self.v_index[n]] for n in ARM_JOINTS])
        self.tip_frame = plant.GetFrameByName(TIP_FRAME, instance)
        self.tip_body = self.tip_frame.body().index()
        self.p_BTip = self.tip_frame.GetFixedPoseInBodyFrame().translation().copy()
        self.base_body = plant.GetBodyByName("base", instance).index()
        # Body index -> its frame, for the Jacobians of points fixed in a body.
        self.body_frames = {int(i): plant.get_body(i).body_frame()
                            for i in plant.GetBodyIndices(instance)}
        self._kinematics = None

    @property
    def kinematics(self) -> RobotKinematics:
        """The plant context the controller's systems share for kinematics."""
        if self._kinematics is None:
            self._kinematics = RobotKinematics(self)
        return self._kinematics

    def default_positions(self) -> np.ndarray:
        """All zero: the base at the origin, wheels along +x, arm straight up."""
        return np.zeros(self.nq)

    def positions_from_dict(self, values: dict[str, float]) -> np.ndarray:
        q = self.default_positions()
        for name, value in values.items():
            q[self.q_index[name]] = value
        return q

    def collision_geometries(self, inspector) -> dict:
        """GeometryId -> GeometryInfo for every robot collision geometry."""
        plant = self.plant
        out = {}
        for body_index in plant.GetBodyIndices(self.instance):
            body = plant.get_body(body_index)
            for gid in plant.GetCollisionGeometriesForBody(body):
                name = inspector.GetName(gid).split("::")[-1]
                kind = "joint" if name.startswith("joint_") else "limb"
                X_BG = inspector.GetPoseInFrame(gid)
                out[gid] = GeometryInfo(name=name, kind=kind, body=int(body_index),
                                        X_BG=X_BG,
                                        p_GBo=X_BG.inverse().translation().copy(),
                                        p_BG=X_BG.translation().copy())
        return out


# X.multiply(p) and R.multiply(v) without pydrake's Python wrapper that reshapes the
# result like the argument (the same C++ call; a 3-vector in, a 3-vector out).
transform_point = getattr(RigidTransform.multiply, "__wrapped__", RigidTransform.multiply)
rotate = getattr(RotationMatrix.multiply, "__wrapped__", RotationMatrix.multiply)


def wrap_angle(a: float) -> float:
    """The angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class RobotKinematics:
    """A plant context outside the diagram, re-posed only when the positions change.

    `RobotModel.kinematics` is the one every system of a diagram shares: they all
    read the same positions, so one control step poses it once.
    """

    def __init__(self, robot: RobotModel):
        self.plant = robot.plant
        self.context = robot.plant.CreateDefaultContext()
        self._q = None

    def set(self, q: np.ndarray):
        values = q.tolist()
        if values != self._q:
            self._q = values
            self.plant.SetPositions(self.context, np.array(q, dtype=float))


def make_robot_plant() -> tuple[MultibodyPlant, RobotModel]:
    """A finalized plant holding only the robot (for kinematics without a diagram)."""
    plant = MultibodyPlant(0.0)
    instance = add_robot(plant)
    plant.Finalize()
    return plant, RobotModel(plant, instance)
