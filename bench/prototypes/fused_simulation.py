# Scratch prototype written against the core at commit c4d31a5 (not maintained,
# not linted, not imported by mmdrake). Run: .venv/bin/python bench/prototypes/fused_simulation.py [N]
"""Prototype: how fast can the whole simulation go with a fused controller system,
a float-math integrator and C++ loggers? (scratch; HEAD c4d31a5 core in /tmp/proto)"""
import dataclasses, math, sys, time
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject, SceneGraph, CollisionFilterDeclaration, GeometrySet
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from mmdrake.diagram import add_obstacles, add_room, build_diagram
from mmdrake.integrator import SynchroDriveIntegrator
from mmdrake.robot import RobotModel, add_robot
from mmdrake.scenario import load_scenario

DIAGRAMS = __import__("pathlib").Path(__file__).resolve().parents[2] / "diagrams"


class Fused(LeafSystem):
    """Move-to-goal + avoid-static-obstacle + constant damping + MoveRobot, one calc."""

    def __init__(self, robot, geoms, obstacles, s):
        super().__init__()
        plant = self.plant = robot.plant
        self.pc = plant.CreateDefaultContext()
        self.goal = np.array(s.goal, float)
        a = s.controller.avoid_obstacles
        self.S, self.R, self.G, self.asteer = a.influence, a.margin, a.gain, a.steer_gain
        self.mg, self.msteer = s.controller.move_to_goal.gain, s.controller.move_to_goal.steer_gain
        self.obst = set(obstacles)
        self.geo = {gid: (int(i.body), i.kind, i.X_BG.rotation().matrix().copy(),
                          i.X_BG.translation().copy()) for gid, i in geoms.items()}
        self.frames = {int(b): plant.get_body(b).body_frame()
                       for b in plant.GetBodyIndices(robot.instance)}
        self.world = plant.world_frame()
        self.robot = robot
        self.tip_frame, self.tip_body, self.p_tip = robot.tip_frame, int(robot.tip_body), robot.p_BTip
        qi, vi = robot.q_index, robot.v_index
        self.ix, self.iy, self.ist = qi["base_x"], qi["base_y"], qi["steer"]
        self.vx, self.vy, self.vst, self.varm = vi["base_x"], vi["base_y"], vi["steer"], robot.arm_v
        self.lim = robot.rate_limits
        self.damp = np.ones(7)
        self.base_body = int(robot.base_body)
        self.distance = np.inf
        self.qport = self.DeclareAbstractInputPort("query", AbstractValue.Make(QueryObject()))
        self.pport = self.DeclareVectorInputPort("position", robot.nq)
        self.DeclareVectorOutputPort("rates", BasicVector(7), self.calc)

    def calc(self, context, output):
        q = self.pport.Eval(context)
        plant, pc = self.plant, self.pc
        plant.SetPositions(pc, q)
        err = self.goal - self.tip_frame.CalcPoseInWorld(pc).translation()
        d = self.distance = math.sqrt(err @ err)
        if d <= 0.02:
            output.SetFromVector(np.zeros(7)); return
        wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi
        groups = {self.tip_body: ([self.p_tip], [err * (self.mg / d)])}
        steer = self.msteer * wrap(math.atan2(self.goal[1] - q[self.iy], self.goal[0] - q[self.ix]) - q[self.ist])
        S, R, G, obst, geo = self.S, self.R, self.G, self.obst, self.geo
        for pair in self.qport.Eval(context).ComputeSignedDistancePairwiseClosestPoints(S):
            A, B = pair.id_A, pair.id_B
            if A in obst:
                g = geo.get(B); p_GC, n = pair.p_BCb, -pair.nhat_BA_W
            elif B in obst:
                g = geo.get(A); p_GC, n = pair.p_ACa, pair.nhat_BA_W
            else:
                continue
            if g is None: continue
            m = G * (S - pair.distance) / (S - R)
            body, kind, R_BG, p_BG = g
            pts, fs = groups.setdefault(body, ([], []))
            pts.append(p_BG if kind == "joint" else R_BG @ p_GC + p_BG); fs.append(m * n)
            if body == self.base_body and (n[0] or n[1]):
                steer += self.asteer * m / G * wrap(math.atan2(n[1], n[0]) - q[self.ist])
        tau = np.zeros(self.robot.nv)
        kV = JacobianWrtVariable.kV
        for body, (pts, fs) in groups.items():
            tau += np.concatenate(fs) @ plant.CalcJacobianTranslationalVelocity(
                pc, kV, self.frames[body], np.array(pts).T, self.world, self.world)
        s = q[self.ist]; out = np.empty(7); lim = self.lim
        out[0] = min(max(tau[self.vst] + steer, -lim[0]), lim[0])
        out[1] = tau[self.vx] * math.cos(s) + tau[self.vy] * math.sin(s)
        out[2:] = tau[self.varm]
        ratio = np.max(np.abs(out[1:]) / lim[1:])
        if ratio > 1: out[1:] /= ratio
        output.SetFromVector(out)


class FastIntegrator(SynchroDriveIntegrator):
    """The same exact-arc step in float math (no per-step numpy clip on 8-vectors)."""

    def step(self, q, rates):
        h = self._period
        r = [min(max(v, -l), l) for v, l in zip(rates.tolist(), self._limits.tolist())]
        w, v = r[0], r[1]
        q = q.copy()
        s0 = q[self._i_steer]; s1 = s0 + w * h
        if abs(w * h) > 1e-9:
            dx = v / w * (math.sin(s1) - math.sin(s0)); dy = -v / w * (math.cos(s1) - math.cos(s0))
        else:
            mid = s0 + 0.5 * w * h; dx, dy = v * h * math.cos(mid), v * h * math.sin(mid)
        q[self._i_x] += dx; q[self._i_y] += dy; q[self._i_steer] = s1
        q[self._i_arm] += np.asarray(r[2:]) * h
        return np.minimum(np.maximum(q, self._lower), self._upper)


def fast_diagram(s, fast_integrator=True):
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    plant = MultibodyPlant(0.0); plant.RegisterAsSourceForSceneGraph(sg)
    inst = add_robot(plant); ids = add_obstacles(plant, s.obstacles); add_room(plant, s.room)
    plant.Finalize(); robot = RobotModel(plant, inst)
    geoms = robot.collision_geometries(sg.model_inspector())
    sg.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(list(geoms))))
    q0 = robot.positions_from_dict(dataclasses.asdict(s.start))
    integ = b.AddSystem((FastIntegrator if fast_integrator else SynchroDriveIntegrator)(robot, s.control_period, q0))
    pose = b.AddSystem(MultibodyPositionToGeometryPose(plant))
    b.Connect(integ.GetOutputPort("position"), pose.get_input_port())
    b.Connect(pose.get_output_port(), sg.get_source_pose_port(plant.get_source_id()))
    ctrl = b.AddSystem(Fused(robot, geoms, {g: o.name for g, o in zip(ids, s.obstacles)}, s))
    b.Connect(sg.get_query_output_port(), ctrl.GetInputPort("query"))
    b.Connect(integ.GetOutputPort("position"), ctrl.GetInputPort("position"))
    b.Connect(ctrl.GetOutputPort("rates"), integ.GetInputPort("rates"))
    logger = LogVectorOutput(integ.GetOutputPort("position"), b, s.control_period)
    LogVectorOutput(ctrl.GetOutputPort("rates"), b, s.control_period)
    return b.Build(), ctrl, logger


def time_it(diagram, T):
    sim = Simulator(diagram); sim.Initialize()
    t = time.perf_counter(); sim.AdvanceTo(T); return time.perf_counter() - t


for name in ("fig4_no_obstacles", "fig5_one_obstacle", "fig6_two_obstacles"):
    s = load_scenario(DIAGRAMS / f"{name}.yaml")
    T = 5.0
    ref = build_diagram(s)
    ref.monitor.reset()
    w_ref = min(time_it(ref.diagram, T) for _ in range(3))
    d, ctrl, logger = fast_diagram(s)
    w_fast = min(time_it(d, T) for _ in range(3))
    d2, _, _ = fast_diagram(s, fast_integrator=False)
    w_fast2 = min(time_it(d2, T) for _ in range(3))
    # same trajectory?
    sim = Simulator(d); sim.Initialize(); sim.AdvanceTo(T)
    qf = logger.FindLog(sim.get_context()).data()[:, -1]
    sim2 = Simulator(ref.diagram); ref.monitor.reset(); sim2.Initialize(); sim2.AdvanceTo(T)
    qr = ref.monitor.trajectory()["q"][-1]
    print(f"{name}: current RTF {T / w_ref:.0f}x ({w_ref / T * 1e4:.0f} us/step); "
          f"fused+C++ logs RTF {T / w_fast2:.0f}x; + float integrator {T / w_fast:.0f}x "
          f"({w_fast / T * 1e4:.0f} us/step); |q diff| {np.abs(qf - qr).max():.1e}")
