"""The real-time factor of a fixed set of runs, for timing two commits side by side.

Seven default-controller suite scenes (the slowest kinds: floor K = 5, spheres
K = 3, one open room) and the paper's figure 5, each simulated once; prints the
set's real-time factor (simulated over wall time of `simulate`) and fig5's. Run
it in turn with PYTHONPATH at each commit, several times, nothing else running:

    PYTHONPATH=/path/to/worktree python bench/scripts/step_ab.py
"""

import time

from mmdrake.resources import shipped_scenarios
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import load_scenario
from mmdrake.sim.session import simulate
from mmdrake.tools import scenes

CASES = [("floor", 5, s) for s in (15, 3, 7)] + [("spheres", 3, s) for s in (11, 19, 1)] \
    + [("spheres", 0, 2)]


def rtf(built) -> float:
    start = time.perf_counter()
    result = simulate(built)
    wall = time.perf_counter() - start
    built.release()
    return result.report["steps"] * built.scenario.control_period / wall


def main():
    walls = sims = 0.0
    for family, k, seed in CASES:
        built = build_diagram(scenes.make_scene(seed, k, family))
        start = time.perf_counter()
        result = simulate(built)
        walls += time.perf_counter() - start
        sims += result.report["steps"] * built.scenario.control_period
        built.release()
    fig5 = rtf(build_diagram(load_scenario(shipped_scenarios()["fig5_one_obstacle"])))
    print(f"suite RTF {sims / walls:.2f}  fig5 RTF {fig5:.1f}")


if __name__ == "__main__":
    main()
