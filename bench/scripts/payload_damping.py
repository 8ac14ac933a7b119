"""The pilot's damping with a heavy payload against its fast damping (issue 20).

Runs the suite's scenes (K = 3, spheres and floor, the reachable ones) in dynamic
mode with a 1 kg payload, with the pilot's own choice (`pilot`: late preshaping
from 0.5 kg) or its fast damping given explicitly (`fast`), and prints the reach,
the median time to goal, the median integrated shoulder effort and the contacts.

    python bench/scripts/payload_damping.py pilot 0 10      # damping, first seed, seeds
    python bench/scripts/payload_damping.py fast 300 15
"""

import statistics
import sys

from mmdrake.pilot.damping_choice import fast_damping
from mmdrake.sim.session import run_scenario
from mmdrake.tools import scenes

PAYLOAD = 1.0  # kg


def fast_config() -> dict:
    """`fast_damping` as scenario data (controller.damping)."""
    return {name: {"distances": f.distances.tolist() if f.values.size > 1 else [],
                   "values": f.values.tolist()} for name, f in fast_damping().items()}


def main(damping: str, first: int, count: int):
    overrides = {"dynamics": {"enabled": True, "payload": PAYLOAD}}
    if damping == "fast":
        overrides["controller"] = {"damping": fast_config()}
    runs = []
    for family in ("spheres", "floor"):
        for seed in range(first, first + count):
            if not scenes.reachable(scenes.scene_data(seed, 3, family)):
                continue
            r = run_scenario(scenes.make_scene(seed, 3, family, overrides)).report
            runs.append((r["status"], r["time_to_goal"],
                         r["dynamics"]["integrated_effort"]["shoulder"],
                         bool(r["dynamics"]["contact_force_peaks"])))
            print(f"{family} seed {seed}: {r['status']}", file=sys.stderr, flush=True)
    reached = [r for r in runs if r[0] == "reached"]
    last = first + count - 1
    print(f"{damping}, seeds {first}-{last}: reached {len(reached)}/{len(runs)}, "
          f"median time {statistics.median(r[1] for r in reached):.2f} s, median "
          f"shoulder effort {statistics.median(r[2] for r in reached):.0f} N m s, "
          f"runs with contact {sum(r[3] for r in runs)}")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
