# Scratch prototype written against the core at commit c4d31a5 (not maintained,
# not linted, not imported by mmdrake). Run: .venv/bin/python bench/prototypes/fused_step.py [N]
"""Prototype: the whole control step as one Python function (no per-schema systems)."""
import math, sys, statistics, time
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))  # stepscene
import numpy as np
from stepscene import step_scene
from mmdrake.diagram import build_diagram
from mmdrake.scenario import scenario_from_data
from pydrake.multibody.tree import JacobianWrtVariable, BodyIndex

n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
data = step_scene(n)
try:  # newer cores have controller variants: compare with the paper's method
    scenario = scenario_from_data({**data, "controller": {"method": "paper"}})
except Exception:
    scenario = scenario_from_data(data)
built = build_diagram(scenario)
robot, plant = built.robot, built.plant
ctx = built.diagram.CreateDefaultContext()
ic = built.integrator.GetMyMutableContextFromRoot(ctx)
sg = built.scene_graph.GetMyContextFromRoot(ctx)
qp = built.scene_graph.get_query_output_port()
mc = built.move_robot.GetMyContextFromRoot(ctx)
rates_port = built.move_robot.GetOutputPort("rates")
q0 = built.start_positions(); q1 = q0.copy(); q1[0] += 1e-6

# Resolved once.
pc = plant.CreateDefaultContext()
goal = np.array(built.scenario.goal, float)
cfg = built.scenario.controller
a = cfg.avoid_obstacles
S, R, G = a.influence, a.margin, a.gain
obst = set(built.obstacle_names)
geo = {}
for gid, info in built.robot_geometries.items():
    X = info.X_BG
    p = X.translation().copy() if info.kind == "joint" else None
    geo[gid] = (info.body, info.kind, X.rotation().matrix().copy(), X.translation().copy(), p)
frames = {int(b): plant.get_body(b).body_frame() for b in plant.GetBodyIndices(robot.instance)}
world = plant.world_frame(); kV = JacobianWrtVariable.kV
tip_frame, tip_body, p_tip = robot.tip_frame, robot.tip_body, robot.p_BTip
ix, iy, ist = robot.q_index["base_x"], robot.q_index["base_y"], robot.q_index["steer"]
vx, vy, vst, varm = robot.v_index["base_x"], robot.v_index["base_y"], robot.v_index["steer"], robot.arm_v
lim = robot.rate_limits; damp = built.damping._constant_values
base_body = robot.base_body
mg, sg_gain = cfg.move_to_goal.gain, cfg.move_to_goal.steer_gain
asteer = a.steer_gain

def wrap(x): return (x + math.pi) % (2 * math.pi) - math.pi

def fused(q, query):
    plant.SetPositions(pc, q)
    tip = tip_frame.CalcPoseInWorld(pc).translation()
    err = goal - tip
    d = math.sqrt(err @ err)
    if d <= 0.02:
        return np.zeros(7)
    groups = {int(tip_body): ([p_tip], [err * (mg / d)])}
    dx, dy = goal[0] - q[ix], goal[1] - q[iy]
    steer = sg_gain * wrap(math.atan2(dy, dx) - q[ist])
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(S):
        A, B = pair.id_A, pair.id_B
        if A in obst:
            g = geo.get(B); 
            if g is None: continue
            p_GC, nvec = pair.p_BCb, -pair.nhat_BA_W
        else:
            g = geo.get(A)
            if g is None or B not in obst: continue
            p_GC, nvec = pair.p_ACa, pair.nhat_BA_W
        m = G * (S - pair.distance) / (S - R)
        body, kind, R_BG, p_BG, p_joint = g
        point = p_joint if kind == "joint" else R_BG @ p_GC + p_BG
        pts, fs = groups.setdefault(body, ([], []))
        pts.append(point); fs.append(m * nvec)
        if body == base_body and (nvec[0] or nvec[1]):
            steer += asteer * m / G * wrap(math.atan2(nvec[1], nvec[0]) - q[ist])
    tau = np.zeros(robot.nv)
    for body, (pts, fs) in groups.items():
        J = plant.CalcJacobianTranslationalVelocity(pc, kV, frames[body], np.array(pts).T, world, world)
        tau += np.concatenate(fs) @ J
    s = q[ist]
    out = np.empty(7)
    out[0] = (tau[vst] + steer) / damp[0]
    out[1] = (tau[vx] * math.cos(s) + tau[vy] * math.sin(s)) / damp[1]
    out[2:] = tau[varm] / damp[2:]
    out[0] = min(max(out[0], -lim[0]), lim[0])
    ratio = np.max(np.abs(out[1:]) / lim[1:])
    if ratio > 1: out[1:] /= ratio
    return out

qs = (q0, q1)
def t_fused(i):
    ic.SetDiscreteState(qs[i & 1]); t = time.perf_counter_ns()
    fused(qs[i & 1], qp.Eval(sg)); return time.perf_counter_ns() - t
def t_step(i):
    ic.SetDiscreteState(qs[i & 1]); t = time.perf_counter_ns()
    rates_port.Eval(mc); return time.perf_counter_ns() - t
for i in range(300): t_fused(i); t_step(i)
ic.SetDiscreteState(q0)
ref = rates_port.Eval(mc).copy(); mine = fused(q0, qp.Eval(sg))
print("max |diff|", np.max(np.abs(ref - mine)), ref)
F, St = [], []
for r in range(10):
    F += [t_fused(i) for i in range(300)]; St += [t_step(i) for i in range(300)]
print(f"n={n} step median {statistics.median(St)/1000:.1f} us, fused median {statistics.median(F)/1000:.1f} us")
