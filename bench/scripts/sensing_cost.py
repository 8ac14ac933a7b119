"""What sensed mode costs (issue 21): a control step with the sensors against one
on ground truth, and one sonar reading, in CPU time (`time.process_time`, less
inflated than wall time on a shared machine):

    python bench/scripts/sensing_cost.py
"""

import time

import numpy as np
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.systems.analysis import Simulator

from mmdrake.perception import sonar
from mmdrake.perception.raycast import primitive
from mmdrake.sim.builder import build_diagram
from mmdrake.tools import scenes

SIMULATED = 3.0  # s: each run's first seconds
READINGS = 20  # rounds of the 24 sensors, for the sonar's cost


def step_cost():
    for family, seed in (("spheres", 1), ("floor", 1)):
        for source in ("truth", "sensors"):
            # Ground truth without the timed motion, as sensed mode plans none.
            s = scenes.make_scene(seed, 3, family, {"pilot": {"plan_first": False},
                                                   "perception": {"source": source}})
            built = build_diagram(s)
            simulator = Simulator(built.diagram)
            simulator.Initialize()
            c0 = time.process_time()
            simulator.AdvanceTo(SIMULATED)
            per_step = (time.process_time() - c0) / (SIMULATED / s.control_period)
            print(f"{family} seed {seed} {source}: {per_step * 1e3:.2f} ms CPU a step")


def sonar_cost():
    rng = np.random.default_rng(0)
    bearings, heights = sonar.sensor_bearings(), sonar.sensor_heights()
    cones = [sonar._cone(b) for b in bearings]
    fired_together = len(sonar.firing(0))
    for k in (1, 3, 10):
        shapes = [(primitive((Box(0.4, 0.4, 1.0), Sphere(0.2), Cylinder(0.2, 1.0))[i % 3]),
                   np.eye(3), np.array([*rng.uniform(0.5, 7.5, 2), 0.5]))
                  for i in range(k)]
        per_ring = sonar.SENSORS // sonar.FIRED_TOGETHER
        c0 = time.process_time()
        for _ in range(READINGS):
            for f in range(per_ring):
                fired = sonar.firing(f)
                sonar.readings(shapes, (4.0, 4.0), [bearings[i] for i in fired],
                               [0.0] * len(fired), [cones[i] for i in fired],
                               [heights[i] for i in fired])
        each = (time.process_time() - c0) / (READINGS * per_ring)
        print(f"sonar, {k} obstacles cast: {each * 1e6:.0f} us CPU a firing "
              f"({fired_together} sensors, {sonar.RINGS} rings), "
              f"{each * per_ring * 1e3:.2f} ms a full cycle")


if __name__ == "__main__":
    step_cost()
    sonar_cost()
