"""The paper's four simulations (figures 4-7), built in Python with no scenario file.

Each function returns the `Scenario` dataclass that `scenarios/figN_*.yaml` describes
(tests/test_examples.py checks they stay equal), so a script can change any field
before running it: `run_scenario(scenario)` (mmdrake.sim.session) builds figure 1
of the paper (`build_diagram`), simulates it and, when asked, records it in
Meshcat; `mmdrake.outputs.figures` draws it.

    python examples/paper_runs.py                   # all four, into out/examples/
    python examples/paper_runs.py fig5 fig7 --html  # two of them, with recordings
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mmdrake.sim import config as sc
from mmdrake.sim.validate import validate

ROOM = sc.Room(size=[5.0, 5.0])
GOAL = [4.2, 0.8, 0.5]
SOURCE = "examples/paper_runs.py"


def _start() -> sc.Start:
    """Upper left of the room, the arm raised (paper 5: every run starts so)."""
    return sc.Start(base_x=0.8, base_y=4.2, steer=0.0, waist=-0.6, shoulder=0.1,
                    elbow=0.2, wrist_tilt=0.2)


def _paper_controller(**fields) -> sc.ControllerConfig:
    """The paper's schemas with the threshold and gain its runs use (the paper
    gives none; these are estimates)."""
    return sc.ControllerConfig(
        avoid_obstacles=sc.AvoidObstaclesConfig(gain=3.0, influence=0.3), **fields)


def _scenario(name: str, description: str, **fields) -> sc.Scenario:
    """The paper's method exactly as published (`method: paper`: no extension, no
    pilot)."""
    s = sc.Scenario(name=name, description=description, method="paper", start=_start(),
                    goal=list(GOAL), room=sc.Room(size=list(ROOM.size)), duration=30.0,
                    control_period=0.01, controller=_paper_controller(), **fields)
    validate(s, SOURCE)
    return s


def fig4_no_obstacles() -> sc.Scenario:
    """Figure 4 (Simulation 1): no obstacles, constant damping."""
    return _scenario("fig4_no_obstacles",
                     "Cameron et al. 1993, figure 4: no obstacles, constant damping")


def pillar(position) -> sc.Obstacle:
    """The upright cylinder of figures 5 and 6, at arm height too."""
    return sc.Obstacle(name="pillar", shape=sc.Cylinder(radius=0.3, length=1.2),
                       position=list(position))


def fig5_one_obstacle() -> sc.Scenario:
    """Figure 5 (Simulation 2): one obstacle near the straight path."""
    return _scenario("fig5_one_obstacle",
                     "Cameron et al. 1993, figure 5: one obstacle, constant damping",
                     obstacles=[pillar([2.4, 2.6, 0.6])])


def fig6_two_obstacles() -> sc.Scenario:
    """Figure 6 (Simulation 3): two obstacles along the way."""
    crate = sc.Obstacle(name="crate", shape=sc.Box(size=[0.5, 0.5, 1.0]),
                        position=[3.2, 1.9, 0.5])
    return _scenario("fig6_two_obstacles",
                     "Cameron et al. 1993, figure 6: two obstacles, constant damping",
                     obstacles=[pillar([2.0, 3.1, 0.6]), crate])


def fig7_distance_damping() -> sc.Scenario:
    """Figure 7 (Simulation 4): figure 4 with distance-dependent damping (figure 2).

    Base damping rises 5x from 1.2 m to 0.3 m from the goal; arm damping falls 20x
    from 1.6 m to 0.4 m: the base travels first, the arm preshapes on arrival.
    """
    s = fig4_no_obstacles()
    s.name = "fig7_distance_damping"
    s.description = ("Cameron et al. 1993, figure 7: distance-dependent damping, "
                     "no obstacles")
    base = dict(distances=[0.3, 1.2], values=[5.0, 1.0])
    arm = dict(distances=[0.4, 1.6], values=[0.5, 10.0])
    s.controller.damping = sc.DampingConfig(
        steer=sc.DampingFunction(**base), drive=sc.DampingFunction(**base),
        **{joint: sc.DampingFunction(**arm) for joint in
           ("waist", "shoulder", "elbow", "wrist_tilt", "wrist_twist")})
    validate(s, SOURCE)
    return s


RUNS = {"fig4": fig4_no_obstacles, "fig5": fig5_one_obstacle,
        "fig6": fig6_two_obstacles, "fig7": fig7_distance_damping}


def run(scenario: sc.Scenario, out: Path, *, html: bool = False):
    """Builds the diagram, simulates it, writes the figures (and the recording)."""
    from mmdrake.outputs import figures
    from mmdrake.outputs.files import write_json, write_text
    from mmdrake.sim.session import run_scenario

    result = run_scenario(scenario, record=html, source=SOURCE)
    folder = out / scenario.name
    write_json(folder / "report.json", result.report)
    figures.save_figures(result, folder)
    if figures.dot_available():
        figures.save_diagram_svg(result.built, folder / "diagram.svg")
    if result.html is not None:
        write_text(folder / "recording.html", result.html)
    return result, folder


def main(argv=None) -> int:
    from mmdrake.sim.session import summary_line

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="*", metavar="RUN",
                        help=f"which runs ({', '.join(RUNS)}; default all)")
    parser.add_argument("--out", default="out/examples", help="output folder")
    parser.add_argument("--html", action="store_true", help="also write recordings")
    args = parser.parse_args(argv)
    unknown = [r for r in args.runs if r not in RUNS]
    if unknown:
        parser.error(f"unknown run {unknown[0]!r}; choose from {', '.join(RUNS)}")
    for key in args.runs or RUNS:
        result, folder = run(RUNS[key](), Path(args.out), html=args.html)
        print(f"{summary_line(result.report)} -> {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
