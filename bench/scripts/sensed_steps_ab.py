"""The control steps of six sensed runs, for timing two commits side by side.

Spheres seeds 1, 8, 18 and floor seeds 3, 10, 7 (K = 3) in sensed mode, every step
timed (`simulate(time_steps=True)`); prints the mean, 99th percentile and largest
step and the steps over the 10 ms period. Run it in turn with PYTHONPATH at each
commit, several times, nothing else running:

    PYTHONPATH=/path/to/worktree python bench/scripts/sensed_steps_ab.py
"""

import numpy as np

from mmdrake.sim.builder import build_diagram
from mmdrake.sim.session import simulate
from mmdrake.tools import scenes

CASES = [("spheres", 1), ("spheres", 8), ("floor", 3), ("floor", 10), ("spheres", 18),
         ("floor", 7)]


def main():
    steps = []
    for family, seed in CASES:
        built = build_diagram(scenes.make_scene(seed, 3, family,
                                                {"perception": {"source": "sensors"}}))
        steps.append(simulate(built, time_steps=True).step_times)
        built.release()
    a = np.concatenate(steps) * 1e3
    print(f"mean {a.mean():.3f} ms, p99 {np.percentile(a, 99):.2f} ms, "
          f"max {a.max():.1f} ms, over 10 ms {int((a > 10).sum())} of {len(a)}")


if __name__ == "__main__":
    main()
