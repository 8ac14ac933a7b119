"""Shared fixtures: the paper's four runs, simulated once per test session."""

from pathlib import Path

import pytest

from mmdrake.sim.loading import load_scenario
from mmdrake.sim.session import run_scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER = {
    "fig4": ROOT / "scenarios" / "fig4_no_obstacles.yaml",
    "fig5": ROOT / "scenarios" / "fig5_one_obstacle.yaml",
    "fig6": ROOT / "scenarios" / "fig6_two_obstacles.yaml",
    "fig7": ROOT / "scenarios" / "fig7_distance_damping.yaml",
}


@pytest.fixture(scope="session")
def paper_runs():
    """RunResult of each paper scenario, keyed fig4 ... fig7."""
    return {k: run_scenario(load_scenario(p), source=str(p)) for k, p in PAPER.items()}
