"""Where a run's slowest control steps come from (issue 19's deadline).

Runs one suite scene with every control step timed (`simulate(time_steps=True)`)
and Python's cyclic collector watched (`gc.callbacks`), then prints the slowest
steps with what happened in them: a full (generation 2) collection, or a pilot
check (every 10th step, when the pilot's planning runs its budget).

    python bench/scripts/step_spikes.py warehouse 5 1      # family, K, seed
"""

import gc
import sys
import time

import numpy as np

from mmdrake.sim.builder import build_diagram
from mmdrake.sim.session import simulate
from mmdrake.tools import scenes

SLOWEST = 10  # (count): steps listed


def main(family: str, k: int, seed: int):
    built = build_diagram(scenes.make_scene(seed, k, family))
    full, begun = [], [0.0]

    def watch(phase, info):
        if phase == "start":
            begun[0] = time.perf_counter()
        elif info["generation"] == 2:
            full.append((begun[0], time.perf_counter() - begun[0]))

    gc.callbacks.append(watch)
    start = time.perf_counter()
    result = simulate(built, time_steps=True)
    gc.callbacks.remove(watch)
    steps = result.step_times
    ends = start + np.cumsum(steps)
    in_step = {int(np.searchsorted(ends, t)): d for t, d in full}
    print(f"{family} K={k} seed {seed}: {result.status}, {len(steps)} steps, median "
          f"{np.median(steps) * 1e3:.2f} ms, max {steps.max() * 1e3:.1f} ms, "
          f"{int((steps > built.scenario.control_period).sum())} over the period, "
          f"{len(full)} full collections")
    for i in np.argsort(steps)[::-1][:SLOWEST]:
        why = [f"full collection {in_step[i] * 1e3:.0f} ms"] if i in in_step else []
        why += ["pilot check"] if i % 10 == 0 else []
        print(f"  step {i}: {steps[i] * 1e3:.1f} ms  {', '.join(why)}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
