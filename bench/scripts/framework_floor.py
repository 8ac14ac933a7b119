"""What the framework alone costs in one control step (issue 19's measurement).

Every Python calc of the step's systems is replaced, before the diagram is built, by
one that evaluates the inputs the system has connected and writes nothing: the same
diagram, ports, prerequisites and Evals, no math. Compare with `mmdrake bench --only
step` (the real step and Drake's floor, timed the same way):

    python bench/scripts/framework_floor.py 10 stub   # framework alone, 10 obstacles
    python bench/scripts/framework_floor.py 10 real   # the real step, same timing
"""

import importlib
import statistics
import sys

from mmdrake.core import (
    avoid_past,
    avoid_static_obstacle,
    damping,
    move_robot,
    move_to_goal,
    noise,
)
from mmdrake.extensions import (
    avoid_self,
    circulation,
    force_steering,
    joint_limits,
    standoff,
    unwind,
    velocity_damper,
)
from mmdrake.pilot import commanded_base, move_to_waypoint, supervisor
from mmdrake.sim.builder import build_diagram
from mmdrake.sim.loading import scenario_from_data

# The module (the package exports a function of the same name).
step_cost = importlib.import_module("mmdrake.tools.bench.step_cost")
MODULES = (move_robot, avoid_static_obstacle, move_to_goal, damping, noise, avoid_past,
           avoid_self, circulation, force_steering, joint_limits, standoff, unwind,
           velocity_damper, commanded_base, move_to_waypoint, supervisor)
# Inputs the real calcs read only sometimes (switched-off schemas, the pilot's sense).
SOMETIMES = {"gain_scale", "extra_gain", "circulation_scale", "repulsion_scale",
             "unwind_scale", "route_heading", "goal_distance"}


def stub(self, context, output):
    ports = getattr(self, "_stub_ports", None)
    if ports is None:
        ports = self._stub_ports = [
            self.get_input_port(i) for i in range(self.num_input_ports())
            if self.get_input_port(i).get_name() not in SOMETIMES
            and self.get_input_port(i).HasValue(context)]
    for port in ports:
        port.EvalAbstract(context)


def stub_everything():
    for module in MODULES:
        for value in list(vars(module).values()):
            if isinstance(value, type) and value.__module__ == module.__name__:
                for name in list(vars(value)):
                    if name.startswith("_calc"):
                        setattr(value, name, stub)
                if "_setting" in vars(value):
                    value._setting = lambda self, name: (
                        lambda context, output: stub(self, context, output))


def main(n: int, mode: str):
    if mode == "stub":
        stub_everything()
    built = build_diagram(scenario_from_data(step_cost.step_scene(n), source="step"))
    timers = step_cost._timers(built)
    for i in range(300):
        timers["step"](i)
        timers["floor"](i)
    steps, floors = [], []
    for _ in range(10):
        steps += [timers["step"](i) for i in range(300)]
        floors += [timers["floor"](i) for i in range(300)]
    print(f"{mode}, {n} obstacles: step median {statistics.median(steps) / 1e3:.1f} us, "
          f"floor {statistics.median(floors) / 1e3:.1f} us")


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2])
