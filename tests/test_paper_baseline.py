"""The paper's four runs (figures 4-7) are the same as before the layered layout.

tests/data/paper_runs_a0f9d84.json holds their reports and every tenth row of their
positions, recorded at commit a0f9d84 (one package, MoveRobot holding every
extension). The core alone must reproduce them: same status and steps, and time to
goal, final error, clearance and base path to 1e-9; positions to 1e-12.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from mmdrake.sim.loading import load_scenario
from mmdrake.sim.session import run_scenario

DATA = json.loads((Path(__file__).parent / "data" / "paper_runs_a0f9d84.json").read_text())
SCENARIOS = Path(__file__).resolve().parents[1] / "mmdrake" / "scenarios"


@pytest.mark.parametrize("name", sorted(DATA["runs"]))
def test_paper_run_matches_the_recorded_run(name):
    recorded = DATA["runs"][name]
    result = run_scenario(load_scenario(SCENARIOS / f"{name}.yaml"))
    report = result.report
    before = recorded["report"]
    assert report["status"] == before["status"] == "reached"
    assert report["steps"] == before["steps"]
    for key in ("time_to_goal", "final_error", "min_clearance", "base_path_length",
                "min_self_clearance"):
        if before[key] is None:
            assert report[key] is None, key
        else:
            assert report[key] == pytest.approx(before[key], abs=1e-9), key
    q = result.trajectory["q"][recorded["q_indices"]]
    np.testing.assert_allclose(q, np.array(recorded["q"]), rtol=0, atol=1e-12)


def test_paper_runs_hold_no_extension_and_no_pilot():
    """`method: paper` is the core alone: no system from mmdrake.extensions or
    mmdrake.pilot in the diagram."""
    from mmdrake.sim.builder import build_diagram

    built = build_diagram(load_scenario(SCENARIOS / "fig5_one_obstacle.yaml"))
    modules = {type(s).__module__ for s in built.diagram.GetSystems()}
    mine = {m for m in modules if m.startswith("mmdrake.")}
    assert mine and all(m.startswith(("mmdrake.core.", "mmdrake.sim.")) for m in mine), mine
    assert "mmdrake.sim.monitor" in mine  # the monitor only observes
    assert built.pilot is None
