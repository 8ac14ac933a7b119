"""Benchmarks: control-step cost beside Drake's floor, simulation speed, success suite.

- `step_cost`: one control step with 0, 1, 10, 100 obstacles beside the raw Drake
  calls it cannot avoid;
- `speed`: the real-time factor of each paper scenario, without and with the HTML
  recording;
- `suite`: seeded random scenes x K x families x controller variants, serially, on
  every local core or on a Dask cluster; `summary` sums their outcomes up;
- `run` runs the selected parts into one report, `report` writes it (REPORT.md,
  report.json; `plots` draws its figures) and `cli` is `mmdrake bench`.

Generated reports go to out/bench/ (not kept in git); bench/RESULTS.md keeps the
measured tables with the commands that make them.
"""

from mmdrake.tools.bench.cli import register_cli
from mmdrake.tools.bench.common import BenchError, machine_info
from mmdrake.tools.bench.report import markdown, targets, write_report
from mmdrake.tools.bench.run import BenchOptions, bench
from mmdrake.tools.bench.speed import paper_scenarios, sim_speed
from mmdrake.tools.bench.step_cost import measure_step, step_cost, step_scene
from mmdrake.tools.bench.suite import (
    BREAKDOWN,
    SceneTask,
    classify,
    comparable,
    make_tasks,
    run_scene,
    run_suite,
    time_breakdown,
)
from mmdrake.tools.bench.summary import envelope, summarize

__all__ = [
    "BREAKDOWN", "BenchError", "BenchOptions", "SceneTask", "bench", "classify",
    "comparable", "envelope", "machine_info", "make_tasks", "markdown",
    "measure_step", "paper_scenarios", "register_cli", "run_scene", "run_suite",
    "sim_speed", "step_cost", "step_scene", "summarize", "targets", "time_breakdown",
    "write_report",
]
