"""The figures: images of the expected size, not blank, showing what the run did."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from mmdrake.core.robot import BASE_RADIUS
from mmdrake.outputs import figures
from mmdrake.outputs.figures import geometry
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import load_scenario
from mmdrake.sim.recording import make_meshcat
from mmdrake.sim.session import simulate

ROOT = Path(__file__).resolve().parents[1]


def _short(name: str, duration: float = 5.0, **changes):
    s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    s.duration = duration
    for k, v in changes.items():
        setattr(s, k, v)
    return s


@pytest.fixture(scope="session")
def runs():
    """fig5 with its obstacle and without it, 5 s each, and a fig7 run."""
    with_obstacle = simulate(build_diagram(_short("fig5_one_obstacle")))
    without = simulate(build_diagram(_short("fig5_one_obstacle", obstacles=[])))
    damped = simulate(build_diagram(_short("fig7_distance_damping", 4.0)))
    return {"with": with_obstacle, "without": without, "fig7": damped}


@pytest.fixture(scope="session")
def pngs(runs, tmp_path_factory):
    """Every figure of each run, written with save_figures: {run: {name: path}}."""
    out = {}
    for key, result in runs.items():
        folder = tmp_path_factory.mktemp(f"figures_{key}")
        out[key] = figures.save_figures(result, folder)
    return out


def _colours(px: np.ndarray) -> int:
    """How many distinct RGB colours an image has."""
    return len(np.unique((px[..., 0] << 16) | (px[..., 1] << 8) | px[..., 2]))


def _pixels(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def test_every_figure_has_its_size_and_is_not_blank(pngs):
    for key, paths in pngs.items():
        assert set(paths) == set(figures.FIGURES)
        for name, path in paths.items():
            img = Image.open(path)
            assert img.format == "PNG"
            assert img.size == figures.SIZES[name], (key, name)
            px = _pixels(path)
            # Mostly white paper, but with real drawing on it.
            non_white = np.mean(np.any(px < 235, axis=2))
            assert 0.02 < non_white < 0.9, (key, name, non_white)
            assert _colours(px) > 50


def _brown(px: np.ndarray) -> int:
    """Pixels of the obstacle's colour (0.60, 0.42, 0.28), seen through alpha 0.75."""
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    return int(np.sum((abs(r - 178) < 22) & (abs(g - 140) < 22) & (abs(b - 112) < 22)))


@pytest.mark.parametrize("name", ["top_view", "front_view", "time_plots"])
def test_obstacle_changes_the_picture(pngs, name):
    a, b = _pixels(pngs["with"][name]), _pixels(pngs["without"][name])
    changed = np.mean(np.any(np.abs(a - b) > 40, axis=2))
    assert changed > 0.01, f"{name}: only {changed:.2%} of pixels differ"
    if name != "time_plots":
        assert _brown(a) > 2000 and _brown(b) < 200, (_brown(a), _brown(b))


def test_damping_plot_shows_the_functions(pngs):
    # Constant damping (fig5) against figure 2's piecewise-linear functions (fig7).
    a, b = _pixels(pngs["with"]["damping"]), _pixels(pngs["fig7"]["damping"])
    assert np.mean(np.any(np.abs(a - b) > 40, axis=2)) > 0.01


def test_figures_are_deterministic(runs, tmp_path):
    one = figures.save_png(figures.top_view(runs["with"]), tmp_path / "a.png")
    two = figures.save_png(figures.top_view(runs["with"]), tmp_path / "b.png")
    assert one.read_bytes() == two.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]  # no temps


def test_hull_is_the_convex_hull():
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [0.5, 1.5], [2, 1]])
    hull = geometry.hull(square)
    assert sorted(map(tuple, hull.tolist())) == [(0, 0), (0, 2), (2, 0), (2, 2)]


def test_outlines_are_exact_projections(runs):
    """The base body (a cylinder of the published 0.343 m radius) projects to its
    circle seen from above, and to its 0.55 m side seen from the front."""
    result = runs["without"]
    built = result.built
    robot_outlines, world = geometry.outlines(built)
    assert world == []      # no obstacles; the floor is not drawn as a shape
    plant = built.plant
    context = plant.CreateDefaultContext()
    q = result.trajectory["q"][0]
    plant.SetPositions(context, q)
    base = next(o for o in robot_outlines
                if o.body == built.robot.base_body and len(o.points)
                and np.isclose(np.ptp(o.points[:, 2]), 0.55))
    pts = base.world_points(plant.EvalBodyPoseInWorld(context, plant.get_body(base.body)))
    top = geometry.hull(pts[:, :2])
    centre = q[[built.robot.q_index["base_x"], built.robot.q_index["base_y"]]]
    radii = np.linalg.norm(top - centre, axis=1)
    assert np.allclose(radii, BASE_RADIUS, atol=1e-6)
    front = geometry.hull(pts[:, [0, 2]])
    assert np.ptp(front[:, 0]) == pytest.approx(2 * BASE_RADIUS, abs=1e-3)
    assert np.ptp(front[:, 1]) == pytest.approx(0.55, abs=1e-9)


def test_pose_indices_span_the_run(runs):
    traj = runs["with"].trajectory
    idx = figures.pose_indices(traj, 6)
    assert idx[0] == 0 and idx[-1] == len(traj["t"]) - 1
    assert len(idx) == 6 and np.all(np.diff(idx) > 0)
    assert list(figures.pose_indices(traj, 1)) == [0]
    empty = {k: v[:0] for k, v in traj.items()}
    assert len(figures.pose_indices(empty, 6)) == 0


def test_diagram_dot_has_every_system_and_connection():
    built = build_diagram(_short("fig5_one_obstacle"), meshcat=make_meshcat())
    dot = figures.diagram_dot(built)
    for system in built.diagram.GetSystems():
        assert f"<b>{system.get_name()}</b>" in dot
    edges = [line for line in dot.splitlines() if "->" in line]
    assert len(edges) == len(built.diagram.connection_map())
    # The feedback edge of figure 1: MoveRobot's rates into the integrator.
    assert sum("constraint=false" in e for e in edges) >= 1


@pytest.mark.skipif(shutil.which("dot") is None,
                    reason="Graphviz missing: bash scripts/setup-system.sh test")
def test_diagram_svg_is_valid_svg_naming_the_parts(tmp_path):
    built = build_diagram(_short("fig5_one_obstacle"), meshcat=make_meshcat())
    path = figures.save_diagram_svg(built, tmp_path / "diagram.svg")
    root = ET.parse(path).getroot()
    assert root.tag.endswith("svg")
    text = " ".join(t.text or "" for t in root.iter() if t.tag.endswith("text"))
    for name in ("integrator", "move_to_goal", "avoid_static_obstacle", "move_robot",
                 "artificial_damping", "scene_graph", "position_to_pose",
                 "meshcat_visualizer(scene)", "wrenches_0", "wrenches_1", "rates"):
        assert name in text, name


def test_time_plots_show_the_speed_the_force_asks_for(runs):
    """The base panel draws the drive speed the base's pseudo-force asks for
    (MoveRobot's first `drive_speeds` stage) beside the commanded drive."""
    import matplotlib.pyplot as plt

    fig = figures.time_plots(runs["with"])
    try:
        lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
        asked = lines["speed the force asks (m/s)"].get_ydata()
        speeds = runs["with"].trajectory["drive_speeds"]
        assert np.array_equal(asked, speeds[:, 0])
        drive = np.abs(lines["drive (m/s)"].get_ydata())
        assert np.all(drive <= asked + 1e-9)  # the stages only take speed away
    finally:
        plt.close(fig)


def test_the_top_view_draws_the_pilots_timed_motion(runs):
    """scenarios/pilot_timed.yaml: the top view has the planned base motion as a
    line through the planned states, under the base's path; the paper's runs
    (no pilot) have none."""
    timed = simulate(build_diagram(load_scenario(ROOT / "scenarios" / "pilot_timed.yaml")))
    fig = figures.top_view(timed)
    (line,) = [ln for ln in fig.axes[0].get_lines()
               if ln.get_label() == "planned base motion"]
    states = timed.built.pilot.planned_motion.states
    assert np.array_equal(np.column_stack(line.get_data()), states[:, :2])
    paper = figures.top_view(runs["with"])
    assert "planned base motion" not in [ln.get_label() for ln in paper.axes[0].get_lines()]
