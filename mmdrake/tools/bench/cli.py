"""`mmdrake bench`: its arguments, their checks (one-line errors) and the console
summary."""

from __future__ import annotations

import argparse
import contextlib
import os
import shlex
import sys
from pathlib import Path

from mmdrake.tools import scenes
from mmdrake.tools.bench.common import DYNAMIC_VARIANT, BenchError, Progress
from mmdrake.tools.bench.report import fmt, write_report
from mmdrake.tools.bench.run import PARTS, BenchOptions, bench

DEFAULT_OUT = Path("out") / "bench"


def _parse_variant(text: str) -> tuple[str, dict]:
    """NAME=FILE.yaml or NAME=<inline YAML mapping> -> (name, overrides)."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise BenchError(f"--variant needs NAME=FILE.yaml or NAME='{{yaml}}', "
                         f"got {text!r}")
    from mmdrake.sim.config import ScenarioError
    from mmdrake.sim.yaml12 import parse

    path = Path(value)
    try:
        is_file = path.is_file()
    except (OSError, ValueError):  # inline YAML longer than a file name may be
        is_file = False
    try:
        if not is_file and path.suffix in (".yaml", ".yml") and "\n" not in value:
            raise BenchError(f"--variant {name}: no such file {value}")
        text = path.read_text() if is_file else value
        overrides = parse(text, f"--variant {name}")
    except OSError as e:
        raise BenchError(f"--variant {name}: cannot read {value}: "
                         f"{e.strerror or e}") from None
    except UnicodeDecodeError:
        raise BenchError(f"--variant {name}: {value} is not UTF-8 text") from None
    except ScenarioError as e:
        raise BenchError(str(e)) from None
    overrides = {} if overrides is None else overrides
    if not isinstance(overrides, dict):
        raise BenchError(f"--variant {name}: overrides must be a mapping, "
                         f"got {overrides!r:.60}")
    try:
        scenes.make_scene(0, 1, "mixed", overrides)
    except ScenarioError as e:
        raise BenchError(f"--variant {name}: {e.field}: {e.problem}") from None
    return name, overrides


def _int_at_least(minimum: int):
    """An argparse type: an integer of at least `minimum`."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {v}")
        return v
    return parse


_positive, _non_negative = _int_at_least(1), _int_at_least(0)


def _handler(args) -> int:
    try:
        return _handle(args)
    except (BenchError, ValueError, argparse.ArgumentTypeError) as e:
        print(f"mmdrake bench: error: {e}", file=sys.stderr)
        return 2


def _write_scene(args, variants: dict) -> int:
    """--write-scene: one scene as a scenario file, with the first variant's overrides."""
    seed, k, path = args.write_scene
    try:
        seed, k = _non_negative(seed), _non_negative(k)
        family = (args.families or ["mixed"])[0]
        overrides = next(iter(variants.values()))
        written = scenes.write_scene(path, seed, k, family, overrides)
    except (argparse.ArgumentTypeError, ValueError) as e:
        raise BenchError(f"--write-scene SEED K PATH: {e}") from None
    except OSError as e:
        raise BenchError(f"--write-scene SEED K PATH: cannot write {path}: "
                         f"{e.strerror or e}") from None
    print(f"scene {scenes.scene_name(seed, k, family)}: {written}")
    return 0


def _options(args, variants: dict) -> BenchOptions:
    """The run's options: the defaults (or --quick's) with the ones given."""
    parts = tuple(args.only) if args.only else PARTS
    common = dict(scenes=args.scenes, seed=args.seed,
                  ks=tuple(args.k) if args.k else None,
                  families=tuple(args.families) if args.families else None,
                  workers=args.workers, scheduler=args.scheduler)
    if args.quick:
        opts = BenchOptions.quick_options(**common, variants=variants, parts=parts)
    else:
        opts = BenchOptions(**{k: v for k, v in common.items() if v is not None},
                            variants=variants, parts=parts)
    if any(k > scenes.MAX_K for k in opts.ks):
        raise BenchError(f"--k: at most {scenes.MAX_K} obstacles, got {max(opts.ks)}")
    return opts


def _check_out(out: Path) -> None:
    """Fails when the report could not be written in `out`, without leaving it made:
    the folders missing are made and removed at once (the report makes them again)."""
    from mmdrake.outputs.files import signals_held

    if out.exists() and not out.is_dir():
        raise BenchError(f"--out {out}: is a file, not a folder")
    missing = []
    folder = out
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    with signals_held():
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise BenchError(f"--out {out}: cannot write the report to {out}: "
                             f"{e.strerror or e}") from None
        finally:
            for made in missing:
                with contextlib.suppress(OSError):
                    made.rmdir()
    if not os.access(out if out.exists() else folder, os.W_OK | os.X_OK):
        raise BenchError(f"--out {out}: cannot write the report to {out}: "
                         "permission denied")


def _handle(args) -> int:
    variants = dict(_parse_variant(v) for v in args.variant) if args.variant \
        else {"default": {}}
    if args.dynamics:  # the dynamic mode beside the variants (issue 20)
        variants[DYNAMIC_VARIANT] = {"dynamics": {"enabled": True}}
    if args.sensors:  # the sensed mode beside the variants (issue 21)
        variants["sensors"] = {"perception": {"source": "sensors"}}
    if args.write_scene is not None:
        return _write_scene(args, variants)
    opts = _options(args, variants)
    out = Path(args.out) if args.out else DEFAULT_OUT
    _check_out(out)  # fail before the benchmark; the folder is made when written
    progress = Progress()
    report = bench(opts, progress=progress)
    progress.done()
    report["command"] = shlex.join(["mmdrake", *sys.argv[1:]]) \
        if sys.argv[1:2] == ["bench"] else "mmdrake bench"
    written = write_report(report, out)
    print(_console_summary(report))
    print(f"report: {written['markdown']} and {written['json']}")
    return 0


def _console_summary(report: dict) -> str:
    lines = []
    for r in report.get("step_cost", []):
        lines.append(f"step {r.get('variant', '')}, {r['obstacles']:3d} obstacles: median "
                     f"{r['step_median_s'] * 1e6:6.0f} us, p90 {r['step_p90_s'] * 1e6:6.0f}"
                     f" us, floor {r['floor_median_s'] * 1e6:5.0f} us, ratio "
                     f"{fmt(r['ratio_median'], '.1f')}")
    for r in report.get("sim_speed", []):
        lines.append(f"{r['scenario']}: {r['status']}, RTF {fmt(r.get('plain_rtf'), '.0f')}"
                     f"x, with recording {fmt(r.get('recording_rtf'), '.0f')}x")
    for r in report.get("suite", {}).get("summary", []):
        lines.append(f"suite {r['variant']}/{r['family']} K={r['k']}: {r['reached']}/"
                     f"{r['scenes']} reached, {r['collisions']} collisions, "
                     f"{r['stuck']} stuck, {r['timeout']} timeout, {r['unreachable']} "
                     f"unreachable")
    for t in report.get("targets", []):
        mark = {True: "met", False: "NOT met", None: "-"}[t["met"]]
        lines.append(f"target: {t['target']}: {t['measured']} ({mark})")
    return "\n".join(lines)


HELP = """\
Benchmarks the controller and writes a report (REPORT.md, report.json, plots)
with the machine, versions and date, into out/bench/ (--out to change):

  control-step cost  median and p90 of one control step with 0, 1, 10, 100
                     obstacles beside the floor (the raw Drake calls it needs)
  simulation speed   real-time factor of each paper scenario (scenarios/), with
                     and without the HTML recording
  success suite      N seeded random scenes x K obstacles x scene families:
                     reach rate, collisions, stuck/timeout/unreachable counts,
                     median time to goal over its lower bound, min clearance
  planner            the pilot's time per plan in rooms of 8, 20, 40, 80 m
                     (the same scenes scaled)

The suite uses every local core (--workers) or a Dask cluster (--scheduler;
workers need mmdrake installed, one thread each: `dask worker ADDRESS
--nthreads 1`); the results are the same scene for scene. Timings are printed,
and they vary with the machine's load (recorded in the report).

Scene i uses seed SEED + i; one seed gives the same start and goal for every K
and family, and the obstacles of K = 1 are the first of K = 3 and K = 5.

A variant is a set of scenario overrides (a YAML file or inline YAML): for
example no_timed_motion='{pilot: {plan_first: false}}' runs the default without
the pilot's timed motion.

examples:
  mmdrake bench --quick                       # CI-sized, under a minute
  mmdrake bench                               # full: 100 scenes x K 0 1 3 5
  mmdrake bench --only suite --scenes 20 --k 3 --families floor
  mmdrake bench --only suite --families spheres floor --scenes 30 \\
      --variant \\
      paper='{method: paper, controller: {avoid_obstacles: {gain: 3.0, influence: 0.3}}}' \\
      --variant default='{}'
  mmdrake bench --scheduler tcp://10.0.0.5:8786
  mmdrake bench --write-scene 17 3 scene.yaml --families floor
  mmdrake run scene.yaml                      # replays that scene

bench/RESULTS.md keeps the measured tables, each under the command that makes it.
"""


def register_cli(sub) -> None:
    """Adds `mmdrake bench` to the CLI's subparsers."""
    p = sub.add_parser("bench", help="benchmark step cost, speed and success rate",
                       description=HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="a small run for CI (4 scenes, few timing samples, one "
                        "repeat); its numbers are indicative only")
    p.add_argument("--only", nargs="+", choices=PARTS,
                   help="run only these parts (default: all)")
    p.add_argument("--scenes", type=_positive, metavar="N",
                   help="scenes per K and family (default 100; --quick 4)")
    p.add_argument("--k", type=_non_negative, nargs="+", metavar="K",
                   help="obstacle counts (default 0 1 3 5)")
    p.add_argument("--families", nargs="+", choices=scenes.FAMILIES,
                   help="scene families: mixed (spheres, boxes, cylinders), spheres "
                        "(floating), floor (boxes and cylinders on the floor), "
                        "warehouse (a 40 m hall of racks), shelf (the goal inside a "
                        "cubby), doorway (a wall with one door), clutter (K "
                        "obstacles strewn round the path), people (K people "
                        "crossing the path); default mixed")
    p.add_argument("--variant", action="append", metavar="NAME=OVERRIDES",
                   help="a controller variant: scenario overrides as a YAML file or "
                        "inline YAML, run over the same scenes and reported side by "
                        "side (repeatable; default one variant 'default' = {})")
    p.add_argument("--dynamics", action="store_true",
                   help="add the variant dynamics='{dynamics: {enabled: true}}': the "
                        "dynamic mode (a MultibodyPlant at a 1 ms step) beside the "
                        "others; the speed part times the paper runs in it too")
    p.add_argument("--sensors", action="store_true",
                   help="add the variant sensors='{perception: {source: sensors}}': the "
                        "schemas and the pilot on the sonar's and the camera's map")
    p.add_argument("--workers", type=_positive, metavar="W",
                   help="local processes for the suite (default: every core; 1 runs "
                        "serially in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the suite on the Dask cluster at this scheduler address")
    p.add_argument("--seed", type=_non_negative, default=0,
                   help="seed of the first scene (default 0)")
    p.add_argument("--out", metavar="DIR",
                   help=f"report folder (default {DEFAULT_OUT.as_posix()})")
    p.add_argument("--write-scene", nargs=3, metavar=("SEED", "K", "PATH"),
                   help="write the scene of SEED with K obstacles (of the first "
                        "--families, default mixed; with the first --variant's "
                        "overrides) as a scenario YAML for `mmdrake run`, and exit")
    p.set_defaults(func=_handler)
