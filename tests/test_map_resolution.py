"""The obstacle map's resolution (issue 21): the cameras' points kept one per
CAMERA_VOXEL cell, so the map's distance to the robot is never much more than the
truth's beside what the cameras measured (spheres seed 603 of the bench: a sphere
whose middle is at the base's top, touched with one camera point per VOXEL cell)."""

import numpy as np
import pytest

from mmdrake.perception import obstacle_map
from mmdrake.perception.voxel_map import CAMERA_VOXEL, VOXEL, VoxelMap
from mmdrake.sim.sensing import TRUTH
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes


def test_camera_points_are_kept_one_per_finer_cell_apart_from_the_sonars():
    assert obstacle_map.CAMERA_CELL == CAMERA_VOXEL < VOXEL
    rng = np.random.default_rng(3)
    points = rng.uniform(0.0, 2 * VOXEL, size=(2000, 3))  # 8 VOXEL cells
    sonar_only = VoxelMap().added(points)
    assert len(sonar_only) == 8
    fine_cells = len(np.unique(np.floor(points / CAMERA_VOXEL), axis=0))
    assert fine_cells > 8
    both = sonar_only.added(points, cell=CAMERA_VOXEL)
    assert len(both) == 8 + fine_cells  # a camera point in a sonar point's cell is kept
    assert len(set(both.keys.tolist())) == len(both)
    # Every point given lies within a fine cell's diagonal of one kept.
    fine = VoxelMap().added(points, cell=CAMERA_VOXEL)
    gaps = np.sqrt(((points[:, None, :] - fine.points[None]) ** 2).sum(-1)).min(1)
    assert gaps.max() <= CAMERA_VOXEL * np.sqrt(3)
    assert fine.added(points, cell=CAMERA_VOXEL) is fine  # nothing new


def _base_distances(built, history, q, t):
    """The map's and the truth's nearest distances to the base at positions q, time t."""
    context = built.diagram.CreateDefaultContext()
    built.integrator.GetMyMutableContextFromRoot(context).get_mutable_discrete_state(
        0).SetFromVector(q)
    om = built.systems["obstacle_map"]
    m = [m for time, m in history if time <= t + 1e-9][-1]
    om.GetMyMutableContextFromRoot(context).get_mutable_abstract_state(0).set_value(m)
    out = []
    for system in (om, built.systems[TRUTH]):
        prox = system.GetOutputPort("proximity").Eval(
            system.GetMyContextFromRoot(context))
        out.append(min((d for d, part in zip(prox.distance, prox.part, strict=True)
                        if part == "limb_base"), default=np.inf))
    return out


@pytest.fixture(scope="module")
def sphere_at_the_bases_top():
    scene = scenes.make_scene(603, 3, "spheres", {"perception": {"source": "sensors"}})
    assert scene.obstacles[0].position[2] == pytest.approx(0.60, abs=0.01)
    return run_scenario(scene)


def test_the_base_passes_a_sphere_at_its_top_without_touching_it(sphere_at_the_bases_top):
    r = sphere_at_the_bases_top.report
    assert r["status"] == "reached", r["failure"]
    assert r["min_clearance"] > 0.01


def test_the_maps_distance_beside_the_sphere_is_within_a_centimetre_of_the_truth(
        sphere_at_the_bases_top):
    result = sphere_at_the_bases_top
    traj = result.trajectory
    history = result.built.systems["obstacle_map"].history
    near = np.flatnonzero(traj["clearance"] < 0.05)
    assert len(near) > 20
    excess = []
    for i in near[::3]:
        mapped, truth = _base_distances(result.built, history, traj["q"][i],
                                        traj["t"][i])
        if truth < 0.05:
            excess.append(mapped - truth)
    assert len(excess) > 5
    # What the velocity damper's larger margin in sensed mode allows for.
    assert max(excess) < obstacle_map.DAMPER_MARGIN / 2
