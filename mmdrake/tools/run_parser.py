"""The `mmdrake run` parser: its options, help text and the outputs it lists."""

from __future__ import annotations

import argparse
import math
import shutil
import textwrap

_OUTPUTS = """\
outputs (in --out, default out/<scenario name>/):
  report.json       status, time to goal, clearance, path length, peak speeds
  recording.html    the run in 3D: headless Meshcat recording, one file that plays
                    offline in any browser (drag to orbit; Open Controls > Animations)
  top_view.png      top room view: the robot at several poses, its paths (paper fig. 4-7)
  front_view.png    front room view: the same poses seen from the front wall
  damping.png       each joint's damping function against distance to goal (fig. 2)
  time_plots.png    commanded joint rates, distance to goal and clearance over time
                    (with --dynamics, the joints' efforts against their limits too)
  diagram.svg       the system diagram as built: systems and port connections (fig. 1)

exit status: 0 the run finished and its outputs are written (whatever its status,
unless --expect-goal); 1 the goal was not reached with --expect-goal, or writing an
output failed; 2 a usage error or a bad scenario, output path or override
(one line naming the file, the field and the limit); 130 interrupted (SIGINT),
143 terminated (SIGTERM), at any moment, with no output written or replaced."""


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilogs' layout; wider option column."""

    def __init__(self, prog):
        super().__init__(prog, max_help_position=30)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: `mmdrake <command>: error:
    <message naming the option>`, exit status 2. Its subcommands' parsers are of
    this class too (argparse makes them of the parent's class)."""

    def error(self, message: str):
        message = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {message} ({self.prog} --help lists the "
                     "options)\n")


def wrap(text: str) -> str:
    return textwrap.fill(text, width=min(88, shutil.get_terminal_size().columns - 2))


def _finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def add_run_parser(sub, func) -> argparse.ArgumentParser:
    """Adds `mmdrake run` to the subparsers; `func(args)` runs it."""
    run = sub.add_parser(
        "run", help="run a scenario; write its report, recording and figures",
        description=wrap(
            "Simulate one scenario until the end effector reaches the goal, the robot "
            "is stuck, or the duration ends; then write its report, an HTML "
            "recording, the paper-style figures and the system diagram. A progress "
            "bar is shown on an interactive terminal; at the end a short summary "
            "names the status, the time to goal, the minimum clearance and where the "
            "files are. The scenario is a YAML file or the name of one shipped with "
            "mmdrake (the files of scenarios/: the paper's runs and the pilot's; "
            "--list names them); a file of that name in the current folder wins. "
            "Outputs go under out/ in the current folder."),
        epilog=_OUTPUTS + "\n\nexamples:\n"
               "  mmdrake run --list\n"
               "  mmdrake run fig7_distance_damping\n"
               "  mmdrake run fig5_one_obstacle --out /tmp/fig5 --no-html\n"
               "  mmdrake run scenarios/fig4_no_obstacles.yaml --goal 3.5 1.0 0.6 "
               "--duration 12\n"
               "  mmdrake run fig5_one_obstacle --dynamics",
        formatter_class=Formatter)
    run.add_argument("scenario", nargs="?", metavar="SCENARIO",
                     help="a scenario YAML file, or the name of a shipped one "
                          "(see scenarios/ and --list)")
    run.add_argument("--list", action="store_true",
                     help="list the shipped scenarios (name and description) and exit")
    where = run.add_argument_group("where outputs go")
    where.add_argument("-o", "--out", metavar="DIR",
                       help="output folder (default out/<scenario name>)")
    where.add_argument("--json", metavar="PATH",
                       help="the JSON report (default <out>/report.json)")
    where.add_argument("--html", metavar="PATH",
                       help="the HTML recording (default <out>/recording.html)")
    where.add_argument("--figures", metavar="DIR",
                       help="folder for the PNG figures (default <out>)")
    where.add_argument("--svg", metavar="PATH",
                       help="the diagram SVG (default <out>/diagram.svg)")
    where.add_argument("--no-html", action="store_true",
                       help="skip the HTML recording (runs without Meshcat)")
    where.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    where.add_argument("--no-svg", action="store_true", help="skip the diagram SVG")
    over = run.add_argument_group("overrides (the file is not changed)")
    over.add_argument("--goal", type=_finite_float, nargs=3, metavar=("X", "Y", "Z"),
                      help="the goal of the end effector (m, world frame)")
    over.add_argument("--duration", type=_finite_float, metavar="S",
                      help="the longest simulated time (s)")
    over.add_argument("--seed", type=int, metavar="N", help="the scenario's seed")
    over.add_argument("--dynamics", action="store_true",
                      help="dynamic mode: the robot as a MultibodyPlant with gravity, "
                           "effort limits and contact, driven by a torque controller "
                           "(the scenario's `dynamics: {enabled: true}`)")
    over.add_argument("--perception", choices=("truth", "sensors"),
                      help="what the schemas and the pilot know of the obstacles: "
                           "SceneGraph's truth, or the sonar ring's and the wrist "
                           "camera's map (the scenario's `perception: {source: ...}`)")
    look = run.add_argument_group("recording and figures")
    look.add_argument("--fps", type=_finite_float, metavar="N",
                      help="frames per second of the recording (default 30)")
    look.add_argument("--poses", type=int, default=6, metavar="N",
                      help="robot poses drawn in the room views (default 6)")
    misc = run.add_argument_group("other")
    misc.add_argument("-q", "--quiet", action="store_true",
                      help="print nothing on success (errors still go to stderr)")
    misc.add_argument("--expect-goal", action="store_true",
                      help="exit 1 if the goal is not reached (for scripts and CI)")
    run.set_defaults(func=func)
    return run
