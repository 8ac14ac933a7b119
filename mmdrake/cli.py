"""The command line: `mmdrake run`, `mmdrake symbolic`, `mmdrake bench`."""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from mmdrake.scenario import ScenarioError

# Modules that add their own subcommand through `register_cli(subparsers)`.
_SUBCOMMAND_MODULES = ("mmdrake.symbolic", "mmdrake.bench")


def _run(args) -> int:
    from mmdrake.outputs import write_json
    from mmdrake.run import run_scenario, summary_line
    from mmdrake.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.goal is not None:
        scenario.goal = list(args.goal)
    if args.duration is not None:
        scenario.duration = args.duration
    if args.seed is not None:
        scenario.seed = args.seed
    out = Path(args.out) if args.out else Path("out") / scenario.name
    result = run_scenario(scenario, source=str(args.scenario))
    report_path = Path(args.json) if args.json else out / "report.json"
    write_json(report_path, result.report)
    print(summary_line(result.report))
    print(f"report: {report_path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mmdrake",
        description="Reactive control for mobile manipulation (Cameron et al. 1993) "
                    "in Drake.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    run = sub.add_parser("run", help="run a scenario file",
                         description="Run a scenario file and write its report.")
    run.add_argument("scenario", help="a scenario YAML file (see diagrams/)")
    run.add_argument("--out", help="output folder (default out/<scenario name>)")
    run.add_argument("--json", help="report path (default <out>/report.json)")
    run.add_argument("--goal", type=float, nargs=3, metavar=("X", "Y", "Z"),
                     help="override the goal (m)")
    run.add_argument("--duration", type=float, help="override the run length (s)")
    run.add_argument("--seed", type=int, help="override the seed")
    run.set_defaults(func=_run)
    for name in _SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name != name:
                raise
            continue
        module.register_cli(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as e:
        print(f"mmdrake: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mmdrake: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
