"""The command line: `mmdrake run`, and `symbolic` / `bench` where those modules exist.

`mmdrake run SCENARIO` simulates one scenario, a file or the name of one shipped with
the package (`mmdrake run --list`), and writes, by default under `out/<scenario
name>/` in the current folder: the JSON report, an HTML recording (headless Meshcat,
plays offline in any browser), the paper-style figures as PNG and the system diagram
as SVG. Every output is written to a temporary file and renamed only when the whole
set is ready, so a run that fails or is interrupted leaves no file half-written
(and the previous run's files untouched). SIGINT and SIGTERM end the command at any
moment with exit 130 or 143 and one line: `mmdrake/__main__.py` (the command's
entry) catches them before it imports this module, and `main` hands them to
`signals` before it imports pydrake.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
from pathlib import Path

from mmdrake.tools import signals
from mmdrake.tools.progress import Progress
from mmdrake.tools.run_parser import Formatter, Parser, add_run_parser, wrap

# Modules that add their own subcommand through `register_cli(subparsers)`.
_SUBCOMMAND_MODULES = ("mmdrake.tools.symbolic", "mmdrake.tools.bench")

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

_written: list[Path] = []  # this command's outputs once in place (for an interrupt)

class UsageError(Exception):
    """A bad command-line value found after parsing (exit 2, one line)."""


# ---------------------------------------------------------------- run

def _apply_overrides(scenario, args, source: str):
    """Applies --goal/--duration/--seed/--dynamics/--perception and checks the
    result like the file itself.

    A value that the scenario check rejects is reported against its option.
    """
    from mmdrake.sim.config import ScenarioError
    from mmdrake.sim.limits import clip
    from mmdrake.sim.validate import validate

    given = {}
    if args.goal is not None:
        scenario.goal = [float(v) for v in args.goal]
        given["goal"] = "--goal " + " ".join(f"{v:g}" for v in args.goal)
    if args.duration is not None:
        scenario.duration = float(args.duration)
        given["duration"] = f"--duration {args.duration:g}"
    if args.seed is not None:
        scenario.seed = int(args.seed)
        given["seed"] = clip(f"--seed {args.seed}", 40)
    if getattr(args, "dynamics", False):
        scenario.dynamics.enabled = True
        given["dynamics"] = "--dynamics"
    if getattr(args, "perception", None):
        scenario.perception.source = args.perception
        given["perception.source"] = f"--perception {args.perception}"
    if not given:
        return scenario
    try:
        validate(scenario, source)
    except ScenarioError as e:
        top = e.field.split(".")[0].split("[")[0]
        if top == "control_period" and "duration" in given:
            raise UsageError(f"{given['duration']}: shorter than the control period "
                             f"({scenario.control_period:g} s)") from None
        if top in given:
            raise UsageError(f"{given[top]}: {e.problem}") from None
        raise
    return scenario


def _check_writable(path: Path, option: str) -> None:
    """Fails early (before the run) when `path` could not be written."""
    if path.exists():
        if path.is_dir():
            raise UsageError(f"{option} {path}: is a folder, not a file")
        if not os.access(path, os.W_OK):
            raise UsageError(f"{option} {path}: not writable")
        return
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"{option} {path}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: cannot write in {parent}")


def _output_paths(args, name: str) -> dict[str, Path]:
    """Where each output goes: {kind: path}; kinds switched off are left out."""
    from mmdrake.outputs.figures import FIGURES

    out = Path(args.out) if args.out else Path("out") / name
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: is a file, not a folder")
    paths: dict[str, Path] = {"report": Path(args.json) if args.json
                              else out / "report.json"}
    if not args.no_html:
        paths["html"] = Path(args.html) if args.html else out / "recording.html"
    if not args.no_figures:
        folder = Path(args.figures) if args.figures else out
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"--figures {folder}: is a file, not a folder")
        for fig in FIGURES:
            paths[fig] = folder / f"{fig}.png"
    if not args.no_svg:
        paths["svg"] = Path(args.svg) if args.svg else out / "diagram.svg"
    option = {"report": "--json", "html": "--html", "svg": "--svg"}
    for kind, path in paths.items():
        _check_writable(path, option.get(kind, "--out" if not args.figures
                                         else "--figures"))
    return paths


def _size(path: Path) -> str:
    n = path.stat().st_size
    return f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{max(1, round(n / 1e3))} kB"


def _write_outputs(paths: dict[str, Path], result, args, progress: Progress,
                   warnings: list[str]) -> dict[str, Path]:
    """Writes every output to a temporary file, then renames them all at once.

    Any failure removes every temporary file: either the whole set is replaced
    or none of it is.
    """
    from mmdrake.outputs.files import OutputSet

    written: dict[str, Path] = {}
    out = OutputSet()
    try:
        _write_set(out, paths, result, args, progress, warnings, written)
    finally:
        if out.committed:
            _written.extend(written.values())
    return written


def _write_set(out, paths, result, args, progress, warnings, written):
    """Writes each output into `out`, noting it in `written` (kind: path)."""
    from mmdrake.outputs import figures

    with out:
        def temp(kind: str) -> Path:
            return out.path(paths[kind])

        import json
        temp("report").write_text(json.dumps(result.report, indent=2) + "\n")
        written["report"] = paths["report"]
        if "html" in paths and result.html is not None:
            temp("html").write_text(result.html)
            written["html"] = paths["html"]
        for name in figures.FIGURES:
            if name in paths:
                progress.note(f"drawing {name}")
                figures.render_png(figures.make_figure(name, result, args.poses),
                                   temp(name))
                written[name] = paths[name]
        if "svg" in paths:
            if figures.dot_available():
                temp("svg").write_text(figures.diagram_svg(result.built))
                written["svg"] = paths["svg"]
            elif args.svg:
                raise UsageError(f"--svg {args.svg}: Graphviz 'dot' is not installed "
                                 f"(Debian package graphviz)")
            else:
                warnings.append("diagram.svg skipped: Graphviz 'dot' is not installed "
                                "(bash scripts/setup-system.sh run, or apt-get install "
                                "graphviz)")


def _scenario_file(text: str) -> Path:
    """The file a scenario argument names: a path (which wins) or a shipped name."""
    from mmdrake.resources import find_scenario, shipped_scenarios

    path = find_scenario(text)
    if path is None:
        names = ", ".join(shipped_scenarios())
        raise UsageError(f"{text}: no such file, nor a shipped scenario "
                         f"(shipped: {names})")
    return path


def _list_scenarios() -> int:
    """Prints each shipped scenario's name and the first line of its description."""
    from mmdrake.resources import description, shipped_scenarios

    shipped = shipped_scenarios()
    width = max(map(len, shipped), default=0) + 2
    for name, path in shipped.items():
        print(f"{name:<{width}}{description(path)}".rstrip())
    return EXIT_OK


def _run(args) -> int:
    from mmdrake.sim.loading import load_scenario

    if args.list:
        if args.scenario is not None:
            raise UsageError(f"--list takes no scenario (got {args.scenario})")
        return _list_scenarios()
    if args.scenario is None:
        raise UsageError("name a scenario: a YAML file or a shipped scenario "
                         "(mmdrake run --list names them)")
    if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
        raise UsageError(f"--fps {args.fps:g}: must be a positive number")
    from mmdrake.sim.limits import MAX_POSES

    if args.poses < 1:
        raise UsageError(f"--poses {args.poses}: must be at least 1")
    if args.poses > MAX_POSES:
        raise UsageError(f"--poses {args.poses}: at most {MAX_POSES} (limits.MAX_POSES)")
    for kind in ("html", "figures", "svg"):
        if getattr(args, kind) and getattr(args, f"no_{kind}"):
            raise UsageError(f"--{kind} and --no-{kind} contradict each other")
    path = _scenario_file(args.scenario)
    source = str(path)
    scenario = load_scenario(path)
    scenario = _apply_overrides(scenario, args, source)
    paths = _output_paths(args, scenario.name)

    from mmdrake.sim.session import run_scenario, summary_line

    progress = Progress(scenario.name, enabled=False if args.quiet else None)
    try:
        result = run_scenario(scenario, record="html" in paths, fps=args.fps,
                              progress=progress, source=source)
        progress.note("writing outputs")
        warnings: list[str] = []
        written = _write_outputs(paths, result, args, progress, warnings)
    finally:
        progress.clear()
    if not args.quiet:
        print(summary_line(result.report))
        for w in warnings:
            print(f"mmdrake: warning: {w}", file=sys.stderr)
        folders = sorted({str(p.parent) for p in written.values()})
        where = folders[0] + os.sep if len(folders) == 1 else ", ".join(folders)
        print(f"outputs in {where}:")
        for p in written.values():
            print(f"  {p.name:<16} {_size(p):>8}"
                  + ("" if len(folders) == 1 else f"  {p}"))
    if args.expect_goal and result.status != "reached":
        return EXIT_FAILED
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from mmdrake import __version__

    parser = Parser(
        prog="mmdrake",
        description=wrap(
            "Reactive control for mobile manipulation (Cameron, MacKenzie, Ward, Arkin "
            "and Book, 1993) in Drake: motor schemas, pseudo-wrenches, Jacobians and "
            "artificial damping drive a synchro-drive base with a 5-DOF arm. "
            "Scenarios are YAML files (see scenarios/); the ones shipped with mmdrake "
            "also run by name (mmdrake run --list)."),
        epilog="Run 'mmdrake COMMAND --help' for a command's options.\n"
               "example: mmdrake run fig7_distance_damping",
        formatter_class=Formatter)
    parser.add_argument("--version", action="version", version=f"mmdrake {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                title="commands")
    add_run_parser(sub, _run)
    for name in _SUBCOMMAND_MODULES:
        importlib.import_module(name).register_cli(sub)
    return parser


def main(argv=None) -> int:
    """The command: signal handlers first, then the imports, the parser and the run."""
    previous = signals.install()
    _written.clear()
    try:
        return _main(argv)
    except Exception:
        interrupt = signals.received()
        if interrupt is None:
            raise
        signals.ignore()
        return signals.report(interrupt, _what_was_written())
    except KeyboardInterrupt as e:
        signals.ignore()
        return signals.report(e, _what_was_written())
    finally:
        signals.restore(previous)


def _what_was_written() -> str:
    return "outputs written" if _written else "no output written"


def _main(argv) -> int:
    from mmdrake.outputs.files import signals_held

    # A signal inside a C extension's initialisation would become an ImportError
    # (and pydrake's log of it): the imports hold signals until they are done.
    with signals_held():
        from mmdrake.sim.config import ScenarioError
        importlib.import_module("mmdrake.sim.session")
        importlib.import_module("mmdrake.outputs.figures")
        importlib.import_module("matplotlib.backends.backend_agg")
        parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, UsageError) as e:
        print(f"mmdrake: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:
        if signals.received() is not None:  # what an interrupt became: main reports it
            raise
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"mmdrake: error: cannot write{where}: {e.strerror or e}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
