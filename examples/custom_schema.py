"""Extending mmdrake: a user-written motor schema added to the diagram.

The paper's schemas are Drake LeafSystems with one output, `wrenches` (a
`PseudoWrenches` bundle). A new behaviour is one more such system: here
`AvoidWalls` pushes the base away from the room's walls, which are not obstacles
in the scene (the floor and walls are drawn, not queried). `run_scenario` (and
`build_diagram` under it) takes a factory for it in `extra_schemas`, connects its
`position` input by name and feeds its output to MoveRobot next to move-to-goal and
avoid-static-obstacle, where it is summed and mapped through the base's Jacobian
like any other schema (eq. 3).

The run: a goal close to the top wall. Without the schema nothing knows about the
wall and the base drives about 10 cm into it; with it the base keeps the 21 cm it
started with, and the arm reaches out to the goal.

    python examples/custom_schema.py                # both runs, figures in out/examples
    python examples/custom_schema.py --html         # and HTML recordings
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from mmdrake.core.pseudo_wrench import PseudoWrenches
from mmdrake.core.robot import BASE_RADIUS, RobotModel, wrap_angle
from mmdrake.sim import config as sc
from mmdrake.sim.session import run_scenario
from mmdrake.sim.validate import validate


class AvoidWalls(LeafSystem):
    """A motor schema: a pseudo-force on the base away from each near wall.

    Input  `position` (nq): the plant's positions (connected by name).
    Output `wrenches`: one pseudo-force on the base body at its axis, the sum over
           the walls closer than `influence` to the base's edge, rising linearly
           from 0 at `influence` to `gain` at contact; and a steering pseudo-torque
           turning the wheels toward that force (paper 4.1-4.2 style).
    """

    def __init__(self, robot: RobotModel, room_size, *, gain: float = 2.0,
                 influence: float = 0.4, steer_gain: float = 1.0):
        super().__init__()
        self._robot = robot
        self._size = [float(v) for v in room_size]
        self._gain, self._influence = float(gain), float(influence)
        self._steer_gain = float(steer_gain)
        self._i = [robot.q_index[n] for n in ("base_x", "base_y", "steer")]
        self.DeclareVectorInputPort("position", robot.nq)
        self.DeclareAbstractOutputPort(
            "wrenches", lambda: AbstractValue.Make(PseudoWrenches()), self._calc)

    def wall_gaps(self, x: float, y: float) -> list[tuple[float, np.ndarray]]:
        """(gap from the base's edge to the wall, unit normal into the room)."""
        sx, sy = self._size
        return [(x - BASE_RADIUS, np.array([1.0, 0.0, 0.0])),
                (sx - x - BASE_RADIUS, np.array([-1.0, 0.0, 0.0])),
                (y - BASE_RADIUS, np.array([0.0, 1.0, 0.0])),
                (sy - y - BASE_RADIUS, np.array([0.0, -1.0, 0.0]))]

    def _calc(self, context, output):
        q = self.get_input_port(0).Eval(context)
        x, y, steer_angle = (q[i] for i in self._i)
        force = np.zeros(3)
        for gap, normal in self.wall_gaps(x, y):
            if gap < self._influence:
                force += self._gain * (self._influence - gap) / self._influence * normal
        magnitude = float(np.linalg.norm(force))
        if magnitude == 0.0:
            output.set_value(PseudoWrenches())
            return
        away = math.atan2(force[1], force[0])
        steer = (self._steer_gain * min(1.0, magnitude / self._gain)
                 * wrap_angle(away - steer_angle))
        output.set_value(PseudoWrenches(
            body=[self._robot.base_body], p_BP=[[0.0, 0.0, 0.3]], force=[force],
            torque=[[0.0, 0.0, 0.0]], source=["walls"], steer=steer,
            steer_by_source={"walls": steer}))


def avoid_walls(bc) -> AvoidWalls:
    """The factory `build_diagram(extra_schemas=[...])` calls with a BuildContext."""
    schema = AvoidWalls(bc.robot, bc.scenario.room.size)
    schema.set_name("avoid_walls")
    return schema


def along_the_wall() -> sc.Scenario:
    """A goal near the top wall, reached along it: built in Python, no file."""
    s = sc.Scenario(
        name="along_the_wall",
        description="custom schema example: a goal next to the top wall",
        start=sc.Start(base_x=0.7, base_y=4.45, waist=-0.6, shoulder=0.1, elbow=0.2,
                       wrist_tilt=0.2),
        goal=[4.4, 4.7, 0.7],
        room=sc.Room(size=[5.0, 5.0]),
        duration=20.0)
    # The schemas steer the base here: a timed motion planned by the pilot before
    # the start would drive the base itself, whatever their pull on it.
    s.pilot.plan_first = False
    validate(s, "examples/custom_schema.py")
    return s


def min_wall_gap(result) -> float:
    """The smallest gap between the base's edge and any wall during the run."""
    robot = result.built.robot
    q = result.trajectory["q"]
    x, y = q[:, robot.q_index["base_x"]], q[:, robot.q_index["base_y"]]
    sx, sy = result.built.scenario.room.size
    return float(np.min([x, sx - x, y, sy - y]) - BASE_RADIUS)


def run(scenario: sc.Scenario, with_schema: bool, record: bool = False):
    """Builds and simulates the scenario (recorded when asked), with or without
    AvoidWalls."""
    return run_scenario(scenario, record=record, source="examples/custom_schema.py",
                        extra_schemas=[avoid_walls] if with_schema else ())


def main(argv=None) -> int:
    from mmdrake.outputs import figures
    from mmdrake.outputs.files import write_text
    from mmdrake.sim.session import summary_line

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/examples", help="output folder")
    parser.add_argument("--html", action="store_true", help="also write recordings")
    parser.add_argument("--duration", type=float, help="override the run length (s)")
    args = parser.parse_args(argv)
    scenario = along_the_wall()
    if args.duration:
        scenario.duration = args.duration
    for with_schema in (False, True):
        tag = "with_avoid_walls" if with_schema else "without"
        result = run(scenario, with_schema, record=args.html)
        folder = Path(args.out) / f"{scenario.name}_{tag}"
        figures.save_figures(result, folder)
        if figures.dot_available():
            figures.save_diagram_svg(result.built, folder / "diagram.svg")
        if result.html is not None:
            write_text(folder / "recording.html", result.html)
        print(f"{tag:>17}: {summary_line(result.report)}; closest to a wall "
              f"{min_wall_gap(result) * 100:.0f} cm -> {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
