"""One benchmark run: the options and the parts they select (step cost, simulation
speed, success suite), gathered into one JSON-ready report."""

from __future__ import annotations

import dataclasses
import os
import time

from mmdrake.tools.bench import planner
from mmdrake.tools.bench.common import DYNAMIC_VARIANT, load_average, machine_info
from mmdrake.tools.bench.report import targets
from mmdrake.tools.bench.speed import sim_speed
from mmdrake.tools.bench.step_cost import OBSTACLE_COUNTS, step_cost
from mmdrake.tools.bench.suite import DEFAULT_FAMILIES, DEFAULT_KS, run_suite
from mmdrake.tools.bench.summary import envelope, summarize

PARTS = ("step", "speed", "suite", planner.PART)


@dataclasses.dataclass
class BenchOptions:
    """What `bench` runs (the CLI's options)."""

    scenes: int = 100
    seed: int = 0
    ks: tuple = DEFAULT_KS
    families: tuple = DEFAULT_FAMILIES
    variants: dict = dataclasses.field(default_factory=lambda: {"default": {}})
    workers: int | None = None
    scheduler: str | None = None
    obstacle_counts: tuple = OBSTACLE_COUNTS
    rounds: int = 30
    batch: int = 100
    repeats: int = 3
    parts: tuple = PARTS
    quick: bool = False

    @classmethod
    def quick_options(cls, **kw) -> BenchOptions:
        """A small run for CI: few scenes, timing samples and repeats."""
        base = dict(scenes=4, families=("mixed",), rounds=6, batch=50, repeats=1,
                    quick=True)
        base.update({k: v for k, v in kw.items() if v is not None})
        return cls(**base)


def _suite(opts: BenchOptions, progress) -> dict:
    """The success suite's part of the report: its runs, summary and virtual best."""
    seeds = range(opts.seed, opts.seed + opts.scenes)
    t0 = time.perf_counter()
    outcomes = run_suite(seeds, opts.ks, opts.families, opts.variants,
                         workers=opts.workers, scheduler=opts.scheduler,
                         progress=progress)
    return {"seeds": [opts.seed, opts.seed + opts.scenes - 1],
            "workers": opts.workers or os.cpu_count(), "scheduler": opts.scheduler,
            "wall_s": time.perf_counter() - t0,
            "summary": summarize(outcomes),
            "envelope": envelope(outcomes),
            "outcomes": outcomes}


def bench(opts: BenchOptions, progress=None) -> dict:
    """Runs the selected parts and returns the report (JSON-ready)."""
    progress = progress or (lambda text: None)
    report = {"machine": machine_info(), "options": dataclasses.asdict(opts)}
    t0 = time.perf_counter()
    if "step" in opts.parts:
        report["step_cost"] = step_cost(opts.obstacle_counts, rounds=opts.rounds,
                                        batch=opts.batch, variants=opts.variants,
                                        progress=progress)
    if "speed" in opts.parts:
        report["sim_speed"] = sim_speed(repeats=opts.repeats, progress=progress,
                                        dynamic=DYNAMIC_VARIANT in opts.variants)
    if "suite" in opts.parts:
        report["suite"] = _suite(opts, progress)
    if planner.PART in opts.parts:
        report["planner"] = planner.plan_cost(
            n_scenes=2 if opts.quick else planner.PLAN_SCENES,
            repeats=1 if opts.quick else planner.REPEATS, progress=progress)
    report["wall_s"] = time.perf_counter() - t0
    end_load = load_average()
    if end_load is not None:
        report["machine"]["load_average_1min_end"] = end_load
    report["targets"] = targets(report)
    return report
