"""mmdrake.tools.symbolic: the paper's motion.m (section 3) on Drake's symbolic plant.

The expressions are derived once per module; every numeric check is against Drake's
own numeric plant of the same model file.
"""

import re
import shutil
import subprocess
import time

import numpy as np
import pytest
import sympy as sp
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from mmdrake.core.robot import make_robot_plant, models_dir
from mmdrake.tools import symbolic as sym
from mmdrake.tools.cli import main

# The paper's printed C (section 3), as Mathematica's Splice wrote it.
PAPER_X = ("ee_world->x = x + L4*Cos(q3)*Sin(q4) +\nL5*Cos(q3)*Sin(q4 + q5) +\n"
           "L6*Cos(q3)*Sin(q4 + q5 + q6);")
ELBOW_OFFSET = (0.05, -0.02, 0.03)
N_CONFIGS = 200


@pytest.fixture(scope="module")
def d():
    robot = sym.SymbolicRobot()
    t0 = time.perf_counter()
    out = {"robot": robot,
           "position": robot.position(),
           "pose": robot.pose(),
           "jacobian": robot.jacobian(),
           "elbow": robot.jacobian("elbow", offset=ELBOW_OFFSET, translational=True),
           "mass": robot.mass_matrix(),
           "gravity": robot.gravity()}
    out["seconds"] = time.perf_counter() - t0
    return out


@pytest.fixture(scope="module")
def numeric():
    plant, model = make_robot_plant()
    return plant, model, plant.CreateDefaultContext()


def configs(model, n=N_CONFIGS, seed=5):
    """Random positions within the joint limits (base within 3 m, steer any angle)."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(model.q_lower, -3.0)
    hi = np.minimum(model.q_upper, 3.0)
    return rng.uniform(lo, hi, size=(n, model.nq))


def drake_values(plant, ctx, q):
    """What the generated code must reproduce, from Drake's numeric plant."""
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    tip = plant.GetFrameByName("gripper_tip")
    elbow = plant.GetJointByName("elbow").frame_on_child()
    X = plant.CalcRelativeTransform(ctx, W, tip).GetAsMatrix4()
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tip, np.zeros(3),
                                          W, W)
    Je = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, elbow,
                                                 np.array(ELBOW_OFFSET), W, W)
    return {"position": X[:3, 3], "pose": X, "jacobian": J, "elbow": Je,
            "mass": plant.CalcMassMatrix(ctx),
            "gravity": plant.CalcGravityGeneralizedForces(ctx)}


# ---------------------------------------------------------------- the paper's expression

def test_x_is_the_papers_printed_expression(d):
    r = d["robot"]
    names = {n: r.symbol(n) for n in ("x", "y", "q3", "q4", "q5", "q6", "L4", "L5",
                                      "L6", "d2", "d3")}
    paper_rhs = PAPER_X.split("=", 1)[1].rstrip(";").replace("\n", " ")
    paper = sp.parse_expr(paper_rhs, local_dict={**names, "Cos": sp.cos, "Sin": sp.sin})
    x, y, z = d["position"].matrix
    assert x == paper                                   # the same expression tree
    assert sp.srepr(x) == sp.srepr(paper)
    # y and z: the same chain seen from the side and from above (paper 3's T[0,8]).
    q3, q4, q5, q6 = (names[n] for n in ("q3", "q4", "q5", "q6"))
    L4, L5, L6 = names["L4"], names["L5"], names["L6"]
    s3 = sp.sin(q3)
    assert y == (names["y"] + L4 * s3 * sp.sin(q4) + L5 * s3 * sp.sin(q4 + q5)
                 + L6 * s3 * sp.sin(q4 + q5 + q6))
    assert z == (names["d2"] + names["d3"] + L4 * sp.cos(q4) + L5 * sp.cos(q4 + q5)
                 + L6 * sp.cos(q4 + q5 + q6))
    # Printed in the paper's spliced style, the line reads as the paper's (lower-case
    # C math functions instead of Mathematica's Cos/Sin).
    line = sym.to_c_paper(d["position"]).splitlines()[3]
    assert line == " ".join(PAPER_X.replace("Cos", "cos").replace("Sin", "sin").split())


def test_lengths_are_symbols_read_from_the_model(d):
    r = d["robot"]
    values = {s.name: float(v) for s, v in r.params.items()}
    assert values == pytest.approx({"d2": 0.61, "d3": 0.254, "L4": 0.254, "L5": 0.254,
                                    "L6": 0.152, "g": 9.81}, abs=0)
    free = {s.name for s in d["position"].matrix.free_symbols}
    assert free == {"x", "y", "q3", "q4", "q5", "q6", "L4", "L5", "L6", "d2", "d3"}
    assert not d["position"].matrix.atoms(sp.Float)     # no numbers left in FK


def test_changed_lengths_match_a_changed_model(d):
    """The symbols stand where the model's numbers were: a model file with other
    lengths gives what the derived function gives with those values."""
    urdf = (models_dir() / "mrv2_a251.urdf").read_text()
    new = {"L4": 0.31, "L5": 0.27, "L6": 0.2, "d2": 0.61, "d3": 0.39}
    urdf = urdf.replace('<origin xyz="0 0 0.864"/>', '<origin xyz="0 0 1.0"/>')
    elbow_origin = '<child link="forearm"/>\n    <origin xyz="0.254 0 0"/>'
    tilt_origin = '<child link="wrist"/>\n    <origin xyz="0.254 0 0"'
    assert elbow_origin in urdf and tilt_origin in urdf
    urdf = urdf.replace(elbow_origin, elbow_origin.replace("0.254", "0.31"))
    urdf = urdf.replace(tilt_origin, tilt_origin.replace("0.254", "0.27"))
    urdf = urdf.replace('xyz="0 0 0.152" rpy="0 0 0"/>', 'xyz="0 0 0.2" rpy="0 0 0"/>')
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModelsFromString(urdf, "urdf")
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    fk = sym.make_function(d["pose"])
    r = d["robot"]
    p = [new.get(s.name, float(v)) for s, v in r.params.items()]
    for q in configs(d["robot"].model, n=20, seed=11):
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(),
                                        plant.GetFrameByName("gripper_tip"))
        np.testing.assert_allclose(fk(q, p), X.GetAsMatrix4(), rtol=0, atol=1e-12)


# ---------------------------------------------------------------- generated C

def test_generated_c_compiles_and_matches_drake(d, numeric, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "no C compiler on PATH"
    keys = ("position", "pose", "jacobian", "elbow", "mass", "gravity")
    parts, calls = [], []
    for k in keys:
        name = f"gen_{k}"
        parts.append(sym.to_c(d[k], name))
        n = len(d[k].entries())
        calls.append(f"        {{ double out[{n}]; {name}(q, p_{k}, out);\n"
                     f"          for (int i = 0; i < {n}; i++) printf(\" %.17g\", out[i]);"
                     " }")
    defaults = "\n".join(f"    const double p_{k}[] = GEN_{k.upper()}_P_DEFAULT;"
                         for k in keys)
    nq = d["robot"].model.nq
    harness = f"""
#include <stdio.h>
int main(void)
{{
{defaults}
    int n;
    if (scanf("%d", &n) != 1) return 1;
    for (int c = 0; c < n; c++) {{
        double q[{nq}];
        for (int i = 0; i < {nq}; i++) if (scanf("%lf", &q[i]) != 1) return 1;
{chr(10).join(calls)}
        printf("\\n");
    }}
    return 0;
}}
"""
    src = tmp_path / "generated.c"
    src.write_text("#include <stdio.h>\n" + "\n".join(parts) + harness)
    exe = tmp_path / "generated"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(src), "-lm"], check=True, capture_output=True, text=True)
    Q = configs(d["robot"].model)
    stdin = f"{len(Q)}\n" + "\n".join(" ".join(f"{v:.17g}" for v in q) for q in Q) + "\n"
    run = subprocess.run([str(exe)], input=stdin, check=True, capture_output=True,
                         text=True)
    rows = run.stdout.splitlines()
    assert len(rows) == len(Q)
    plant, _, ctx = numeric
    for q, row in zip(Q, rows, strict=True):
        values = np.array(row.split(), dtype=float)
        expected = drake_values(plant, ctx, q)
        start = 0
        for k in keys:
            n = len(d[k].entries())
            got = values[start:start + n].reshape(d[k].matrix.shape)
            start += n
            np.testing.assert_allclose(got, np.reshape(expected[k], got.shape),
                                       rtol=0, atol=1e-12, err_msg=k)
        assert start == len(values)


def test_c_function_has_a_clear_signature(d):
    code = sym.to_c(d["jacobian"])
    assert "void mmdrake_jacobian(const double q[8], const double p[6], double out[48])" \
        in code
    assert " * p[6]: d2, d3, L4, L5, L6, g;" in code
    assert "#define MMDRAKE_JACOBIAN_P_DEFAULT {0.61, 0.254, 0.254, 0.254, 0.152, 9.81}" \
        in code


# ---------------------------------------------------------------- dynamics

def test_mass_matrix_is_symmetric_and_agrees_with_drake(d, numeric):
    M = d["mass"]
    assert M.symmetric                     # canonical forms of M[i,j] and M[j,i] equal
    assert M.matrix == M.matrix.T
    assert M.matrix[0, 0] == 98            # all the robot's mass moves with base_x
    f = sym.make_function(M)
    plant, _, ctx = numeric
    for q in configs(d["robot"].model, n=50, seed=7):
        plant.SetPositions(ctx, q)
        np.testing.assert_allclose(f(q), plant.CalcMassMatrix(ctx), rtol=0, atol=1e-12)


def test_gravity_terms_agree_with_drake(d, numeric):
    g = d["gravity"]
    r = d["robot"]
    assert r.g in g.matrix.free_symbols
    f = sym.make_function(g)
    plant, _, ctx = numeric
    for q in configs(r.model, n=50, seed=8):
        plant.SetPositions(ctx, q)
        np.testing.assert_allclose(f(q), plant.CalcGravityGeneralizedForces(ctx),
                                   rtol=0, atol=1e-12)
    # Linear in g: the Moon's gravity scales them.
    p = [1.62 if s == r.g else float(v) for s, v in r.params.items()]
    q = configs(r.model, n=1, seed=9)[0]
    plant.SetPositions(ctx, q)
    np.testing.assert_allclose(f(q, p), plant.CalcGravityGeneralizedForces(ctx)
                               * 1.62 / 9.81, rtol=0, atol=1e-12)


def test_symbolic_inertia_gravity_in_masses_and_centres():
    r = sym.SymbolicRobot(inertia="symbolic")
    tau = r.gravity().matrix
    names = {s.name for s in tau.free_symbols}
    assert {"m_upper_arm", "cx_upper_arm", "m_gripper", "cz_gripper", "L4", "g"} <= names
    # The wrist-tilt torque is the gripper's moment alone (paper 3: dynamics).
    q4, q5, q6 = (r.symbol(n) for n in ("q4", "q5", "q6"))
    assert tau[6] == (r.symbol("cz_gripper") * r.g * r.symbol("m_gripper")
                      * sp.sin(q4 + q5 + q6))


# ---------------------------------------------------------------- Python and names

def test_python_function_is_fast_forward_kinematics(d, numeric):
    fk = sym.make_function(d["position"])
    plant, model, ctx = numeric
    tip = plant.GetFrameByName("gripper_tip")
    Q = configs(model, n=100, seed=3)
    for q in Q:
        plant.SetPositions(ctx, q)
        np.testing.assert_allclose(
            fk(q), plant.CalcRelativeTransform(ctx, plant.world_frame(), tip).translation(),
            rtol=0, atol=1e-12)
    compile(sym.to_python(d["position"]), "generated", "exec")   # the printed source


def test_unknown_frame_lists_the_ones_that_exist(d, capsys):
    r = d["robot"]
    with pytest.raises(sym.UnknownNameError) as e:
        r.position("gripper_tipp")
    msg = str(e.value)
    assert "'gripper_tipp'" in msg
    for name in ("gripper_tip", "upper_arm", "world", "elbow", "wrist_twist"):
        assert re.search(rf"\b{name}\b", msg)
    assert main(["symbolic", "--what", "jacobian", "--frame", "elbo"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "--frame" in err and "'elbo'" in err and "elbow" in err


def test_latex_output(d):
    tex = sym.to_latex(d["position"])
    assert (r"p_{x} &= x + L_{4} \cos{\left(q_{3} \right)} \sin{\left(q_{4} \right)}"
            in tex)
    assert sym.to_latex(d["mass"]).count(r"\begin{bmatrix}") == 1


# ---------------------------------------------------------------- the command

def test_command_prints_the_end_effector(capsys):
    assert main(["symbolic"]) == 0
    out = capsys.readouterr().out
    assert ("ee_world.x = x + L4*cos(q3)*sin(q4) + L5*cos(q3)*sin(q4 + q5) "
            "+ L6*cos(q3)*sin(q4 + q5 + q6)") in out.splitlines()
    assert any(line.startswith("ee_world.z = d2 + d3 + L4*cos(q4)")
               for line in out.splitlines())


def test_command_writes_c_atomically(tmp_path, capsys):
    out = tmp_path / "sub" / "J_elbow.c"
    assert main(["symbolic", "--what", "jacobian", "--frame", "elbow", "--lang", "c",
                 "--out", str(out)]) == 0
    text = out.read_text()
    assert "void mmdrake_jacobian_elbow(const double q[8]" in text
    assert [p.name for p in out.parent.iterdir()] == ["J_elbow.c"]   # no temporaries
    assert capsys.readouterr().out == ""


def test_derivation_is_quick(d):
    # Measured about 5 s for all six on this 2-core machine; a generous bound.
    assert d["seconds"] < 30
