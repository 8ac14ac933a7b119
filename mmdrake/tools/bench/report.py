"""The benchmark's report: where it stands against the issue's targets, as Markdown
(REPORT.md) and JSON (report.json) beside its plots, written together atomically."""

from __future__ import annotations

import json
from pathlib import Path

from mmdrake.outputs.files import OutputSet
from mmdrake.tools.bench import moving, planner
from mmdrake.tools.bench.plots import has_failures, plot_failures, plot_step_cost
from mmdrake.tools.bench.suite import BREAKDOWN

FAILED_ROWS = 60  # failed runs listed in REPORT.md; all of them are in report.json
US = 1e6


# ---------------------------------------------------------------------------- targets


def _step_targets(rows: list[dict]) -> list[dict]:
    """The control-step targets (issue 19), for the first variant."""
    out = []
    first = rows[0].get("variant") if rows else None
    step = {r["obstacles"]: r for r in rows if r.get("variant") == first}
    for n, bound in ((10, 5), (0, 4)):
        if n in step and step[n]["ratio_median"] is not None:
            r = step[n]
            out.append({"target": f"control step, {n} obstacles: within {bound}x of "
                                  f"the floor (issue 19)",
                        "measured": f"{r['ratio_median']:.1f}x ("
                                    f"{r['step_median_s'] * US:.0f} us, floor "
                                    f"{r['floor_median_s'] * US:.0f} us)",
                        "met": r["ratio_median"] <= bound})
    if 1 in step and 100 in step:
        g = step[100]["step_median_s"] / step[1]["step_median_s"]
        out.append({"target": "step cost growth from 1 to 100 obstacles < 3x",
                    "measured": f"{g:.2f}x", "met": g < 3})
    return out


def _speed_targets(rows: list[dict]) -> list[dict]:
    fig5 = [r for r in rows if r["scenario"].startswith("fig5")]
    if not fig5:
        return []
    rtf = fig5[0]["plain_rtf"]
    out = [{"target": "fig5 at 100 Hz: >= 50x real time, no recording (issue 19)",
            "measured": f"{rtf:.0f}x", "met": rtf >= 50}]
    dynamic = fig5[0].get("dynamic_rtf")
    if dynamic is not None:
        out.append({"target": "fig5 in dynamic mode at a 1 ms plant step: >= 10x real "
                              "time (issue 20)",
                    "measured": f"{dynamic:.1f}x", "met": dynamic >= 10})
    return out


def _deadline_targets(mine: list[dict], tag: str) -> list[dict]:
    """The suite's timing targets (issue 19): every step within its period, every
    run at 10x real time or faster, the median run at 20x or faster."""
    timed = [r for r in mine if r.get("timed_runs")]
    if not timed:
        return []
    worst = max(r["max_step_s"] for r in timed)
    over = sum(r["steps_over_period"] for r in timed)
    slowest = min(r["min_rtf"] for r in timed)
    medians = [r["median_rtf"] for r in timed]
    return [{"target": f"every control step of every suite run within the 10 ms "
                       f"period (issue 19){tag}",
             "measured": f"max {worst * 1e3:.1f} ms; {over} steps over", "met": over == 0},
            {"target": f"no suite run slower than 10x real time (issue 19){tag}",
             "measured": f"slowest {slowest:.1f}x", "met": slowest >= 10},
            {"target": f"the suite's median run at least 20x real time (issue 19){tag}",
             "measured": f"{min(medians):.1f}x (the lowest cell median)",
             "met": min(medians) >= 20}]


def _time_targets(mine: list[dict], tag: str) -> list[dict]:
    """The time-to-goal targets of one variant, and the other bounds for reference."""
    out = []
    ratios = [r["median_time_ratio"] for r in mine
              if r["k"] == 3 and r["median_time_ratio"] is not None]
    if ratios:
        worst = max(ratios)
        out.append({"target": f"median time to goal at K = 3 within 1.6x of its "
                              f"lower bound (issue 7){tag}",
                    "measured": f"{worst:.2f}x", "met": worst <= 1.6})
    route = [r["median_route_ratio"] for r in mine
             if r["k"] == 3 and r.get("median_route_ratio") is not None]
    if route:
        out.append({"target": f"for reference: median time to goal at K = 3 over "
                              f"the route bound T_route{tag}",
                    "measured": f"{max(route):.2f}x", "met": None})
    for k in (0, 3):
        steer = [r["median_steer_bound_ratio"] for r in mine if r["k"] == k
                 and r.get("median_steer_bound_ratio") is not None]
        if steer:
            out.append({"target": f"for reference: median time to goal at K = {k} "
                                  f"over the steering bound T_steer{tag}",
                        "measured": f"{max(steer):.2f}x", "met": None})
    return out


def _variant_targets(mine: list[dict], tag: str) -> list[dict]:
    """The success-suite targets of one variant's summary rows."""
    col = sum(r["collisions"] for r in mine)
    own = sum(r["self_contacts"] for r in mine)
    out = [{"target": f"success suite: zero collisions for every K{tag}",
            "measured": f"{col} collisions", "met": col == 0},
           {"target": f"success suite: zero self-contacts (issue 7){tag}",
            "measured": f"{own} self-contacts", "met": own == 0}]
    for k, goal in ((3, 0.98), (5, 0.95)):
        cells = [r for r in mine if r["k"] == k and r["reachable_scenes"]]
        if cells:
            hit = sum(r["reach_rate_reachable"] * r["reachable_scenes"] for r in cells)
            n = sum(r["reachable_scenes"] for r in cells)
            out.append({"target": f"reach rate at K = {k} >= {goal:.0%} of reachable "
                                  f"scenes (issue 7){tag}",
                        "measured": f"{hit / n:.1%} of {n}", "met": hit / n >= goal})
    out += _time_targets(mine, tag) + moving.targets(mine, tag)
    out += _deadline_targets(mine, tag)
    reached = sum(r["reached"] for r in mine)
    total = sum(r["scenes"] for r in mine)
    out.append({"target": f"success suite: reach rate as high as possible, "
                          f"every failure classified{tag}",
                "measured": f"{reached}/{total} reached; "
                            f"{sum(r['errors'] for r in mine)} unclassified errors",
                "met": None})
    return out


def targets(report: dict) -> list[dict]:
    """Where the measurements stand against the issue's targets."""
    out = _step_targets(report.get("step_cost", []))
    out += _speed_targets(report.get("sim_speed", []))
    rows = report.get("suite", {}).get("summary", [])
    for variant in dict.fromkeys(r["variant"] for r in rows):
        mine = [r for r in rows if r["variant"] == variant]
        out += _variant_targets(mine, f" [{variant}]" if len(rows) != len(mine) else "")
    out += planner.targets(report.get("planner", []))
    return out


# --------------------------------------------------------------------------- Markdown


def fmt(v, spec: str, none: str = "-") -> str:
    """`v` formatted with `spec`, or `none` for a missing value."""
    return none if v is None else format(v, spec)


def _table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def _header(report: dict) -> list[str]:
    m = report["machine"]
    v = m["versions"]
    return ["# mmdrake benchmark report", "",
            f"- date: {m['date']}; command: `{report.get('command', 'mmdrake bench')}`",
            f"- machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; 1-minute "
            f"load average {fmt(m['load_average_1min'], '.2f')} at the start, "
            f"{fmt(m.get('load_average_1min_end'), '.2f')} at the end (other jobs "
            "slow every timing)",
            f"- versions: Python {m['python']}, drake {v['drake']}, numpy {v['numpy']}, "
            f"mmdrake {v['mmdrake']} (commit {m['commit']}), dask {v['dask']}",
            f"- total wall time: {report['wall_s']:.0f} s", ""]


def _targets_section(rows: list[dict]) -> list[str]:
    lines = ["## Targets", ""]
    lines += _table(["target", "measured", "met"], [
        [t["target"], t["measured"], {True: "yes", False: "**no**", None: "-"}[t["met"]]]
        for t in rows])
    return lines + [""]


def _step_section(rows: list[dict], plots: dict) -> list[str]:
    lines = ["## Control-step cost", "",
             "One control step: the integrator's `rates` input evaluated (every "
             "schema, the damping, MoveRobot, the pose update and query). Floor: "
             "the raw Drake calls alone (pose update + one signed-distance query "
             "at the influence radius, SetPositions, tip pose, the same "
             "Jacobians). Simulator step: `AdvanceTo` one period (adds the "
             "monitor's 2 m query and log, the integrator, the framework).", ""]
    lines += _table(
        ["variant", "obstacles", "pairs in range", "Jacobian bodies",
         "step median (us)", "step p90 (us)", "floor median (us)", "floor p90 (us)",
         "step / floor", "simulator step (us)"],
        [[r.get("variant", "default"), r["obstacles"], r["pairs_in_range"],
          r["jacobian_bodies"],
          f"{r['step_median_s'] * US:.0f}", f"{r['step_p90_s'] * US:.0f}",
          f"{r['floor_median_s'] * US:.0f}", f"{r['floor_p90_s'] * US:.0f}",
          fmt(r["ratio_median"], ".1f"), f"{r['simulator_step_s'] * US:.0f}"]
         for r in rows])
    if "step_cost" in plots:
        lines += ["", f"![step cost]({plots['step_cost']})"]
    return lines + [""]


def _speed_section(rows: list[dict]) -> list[str]:
    lines = ["## Simulation speed (paper scenarios, 100 Hz)", "",
             "Real-time factor = simulated time / wall time of `simulate` "
             "(building the diagram excluded); with recording: Meshcat "
             "recording during the run, then also its export to HTML.", ""]
    dynamic = any("dynamic_rtf" in r for r in rows)
    lines += _table(
        ["scenario", "status", "simulated (s)", "RTF", "RTF recording",
         "RTF recording + export", "HTML (MB)"]
        + (["dynamic: status", "simulated (s)", "RTF"] if dynamic else []),
        [[r["scenario"], r["status"], f"{r['simulated_s']:.2f}",
          fmt(r.get("plain_rtf"), ".0f"), fmt(r.get("recording_rtf"), ".0f"),
          fmt(r.get("recording_rtf_with_export"), ".0f"),
          fmt(r.get("html_bytes") and r["html_bytes"] / 1e6, ".1f")]
         + ([r.get("dynamic_status", "-"), fmt(r.get("dynamic_simulated_s"), ".2f"),
             fmt(r.get("dynamic_rtf"), ".1f")] if dynamic else [])
         for r in rows])
    return lines + [""]


_SUITE_TEXT = (
    "T/T_lb: time to goal over its lower "
    "bound (horizontal distance to the goal less the arm's reach at the "
    "goal height, at the base's top speed 1.22 m/s), median over reached "
    "runs; T/T_route: the same over a bound that counts the obstacles "
    "(the base's shortest collision-free route to within the arm's "
    "reach, `scenes.route_time_lower_bound`); T/T_steer: over a bound "
    "that counts the wheels' start angle instead (the straight bound "
    "plus the time the 75 deg/s steering needs to bring the wheels onto "
    "the goal's line, less what the base gains on the way, "
    "`scenes.steering_time_lower_bound`). Path ratio: the base's "
    "path length over the straight bound's distance; steering "
    "saturated: the time the wheels turn at their 75 deg/s limit "
    "(both medians over reached runs). Failures: unreachable (the "
    "goal below the lowest height the arm reaches without touching the "
    "base, no collision-free base path inside the room, its turret clear, "
    "to within reach of the goal, or "
    "no collision-free final pose: `scenes.reachable`), "
    "stuck (a local minimum: no "
    "progress for the stuck time, or the pilot gave up), timeout. "
    "Collision: min clearance to an obstacle < 0; self-contact: min "
    "clearance between the robot's own non-adjacent parts < 0.")


def _summary_table(summary: list[dict]) -> list[str]:
    return _table(
        ["variant", "family", "K", "scenes", "reached", "reach rate",
         "reach rate of reachable", "success (reached, no contact)", "collisions",
         "self-contacts", "stuck", "timeout", "unreachable", "errors",
         "median T/T_lb", "median T/T_route", "median T/T_steer",
         "median path ratio",
         "median steering saturated (s)", "min clearance (m)",
         "min self-clearance (m)"],
        [[r["variant"], r["family"], r["k"], r["scenes"], r["reached"],
          f"{100 * r['reach_rate']:.0f}%",
          fmt(None if r["reach_rate_reachable"] is None
              else 100 * r["reach_rate_reachable"], ".0f") + "%",
          r["success"], r["collisions"], r["self_contacts"], r["stuck"],
          r["timeout"], r["unreachable"], r["errors"],
          fmt(r["median_time_ratio"], ".2f"), fmt(r.get("median_route_ratio"), ".2f"),
          fmt(r.get("median_steer_bound_ratio"), ".2f"),
          fmt(r.get("median_path_ratio"), ".2f"),
          fmt(r.get("median_steer_saturated_s"), ".1f"),
          fmt(r["min_clearance"], ".3f"), fmt(r["min_self_clearance"], ".3f")]
         for r in summary])


def _breakdown_section(summary: list[dict]) -> list[str]:
    """The table of where the time goes, per cell (means over reached runs)."""
    rows = [r for r in summary if r.get("breakdown")]
    if not rows:
        return []
    lines = ["", "### Where the time goes", "",
             "Means over each cell's reached runs (means add up, medians do not): "
             "T/T_lb = path ratio (the base's path at top speed, over T_lb) + the "
             "time the base drives below top speed, split by what took the speed "
             "away, each over T_lb (MoveRobot's `drive_speeds`, "
             "`bench.time_breakdown`):", ""]
    lines += [f"- {key}: {text}" + (";" if i < len(BREAKDOWN) - 1 else ".")
              for i, (key, text) in enumerate(BREAKDOWN)]
    lines.append("")
    lines += _table(
        ["variant", "family", "K", "runs", "mean T/T_lb", "path"]
        + [key for key, _ in BREAKDOWN],
        [[r["variant"], r["family"], r["k"], r["breakdown"]["runs"],
          f"{r['breakdown']['ratio']:.2f}", f"{r['breakdown']['path']:.2f}"]
         + [f"{r['breakdown'][key]:.2f}" for key, _ in BREAKDOWN] for r in rows])
    return lines


def _timing_section(summary: list[dict]) -> list[str]:
    """The table of control-step wall times and real-time factors, per cell."""
    rows = [r for r in summary if r.get("timed_runs")]
    if not rows:
        return []
    lines = ["", "### Control steps and real-time factors", "",
             "Each run advanced one control period at a time, each step timed "
             "(`simulate(time_steps=True)`: everything the diagram does in one period, "
             "the pilot's work included); real-time factor: simulated time over the "
             "wall time of `simulate`. Timings depend on the machine's load.", ""]
    lines += _table(
        ["variant", "family", "K", "runs", "median step (us)", "worst run's p99 (us)",
         "max step (ms)", "steps over the period", "median RTF", "slowest RTF"],
        [[r["variant"], r["family"], r["k"], r["timed_runs"],
          fmt(r["median_step_s"] and r["median_step_s"] * US, ".0f"),
          fmt(r["worst_p99_step_s"] and r["worst_p99_step_s"] * US, ".0f"),
          fmt(r["max_step_s"] and r["max_step_s"] * 1e3, ".1f"),
          r["steps_over_period"], fmt(r["median_rtf"], ".1f"), fmt(r["min_rtf"], ".1f")]
         for r in rows])
    return lines


def _envelope_section(rows: list[dict] | None) -> list[str]:
    """The table of the best variant per scene (`bench.envelope`)."""
    if not rows:
        return []
    lines = ["", "### The best of the variants, scene by scene", "",
             "For each reachable scene, the fastest variant that reached it: the "
             "virtual best, what choosing the right variant for each task would give "
             "with perfect foresight (`bench.envelope`). It bounds what selecting "
             "among these variants can gain; it is not a controller.", ""]
    lines += _table(
        ["family", "K", "reachable", "reached by some variant", "median best T/T_lb",
         "fastest (scenes)"],
        [[r["family"], r["k"], r["reachable_scenes"], r["reached"],
          fmt(r["median_time_ratio"], ".2f"),
          ", ".join(f"{v} {n}" for v, n in r["fastest"].items())] for r in rows])
    return lines


def _failed_section(outcomes: list[dict]) -> list[str]:
    """The table of failed or colliding runs, with how to replay one."""
    failed = [o for o in outcomes if o["failure"] or o["collided"] or o.get("self_contact")]
    if not failed:
        return []
    lines = ["", f"### Failed or colliding runs ({len(failed)})", "",
             "Replay one: `mmdrake bench --write-scene SEED K scene.yaml "
             "--families FAMILY && mmdrake run scene.yaml`.", ""]
    lines += _table(
        ["variant", "scene", "class", "collided", "why (monitor)",
         "final error (m)", "min clearance (m)", "closest"],
        [[o["variant"], o["scene"], o["failure"] or "reached",
          "**yes**" if o["collided"] else "no", o.get("detail") or "-",
          fmt(o["final_error"], ".3f"), fmt(o["min_clearance"], ".3f"),
          " / ".join(o["closest"]) if o["closest"] else "-"]
         for o in failed[:FAILED_ROWS]])
    if len(failed) > FAILED_ROWS:
        lines.append(f"\n({len(failed) - FAILED_ROWS} more in report.json)")
    return lines


def _suite_section(suite: dict, plots: dict) -> list[str]:
    where = (f"Dask at {suite['scheduler']}" if suite["scheduler"]
             else f"{suite['workers']} local processes")
    lines = ["## Success suite", "",
             f"Scenes: seeds {suite['seeds'][0]}-{suite['seeds'][1]} "
             f"(`mmdrake.tools.scenes`), run on {where} in {suite['wall_s']:.0f} s. "
             + _SUITE_TEXT, ""]
    lines += _summary_table(suite["summary"])
    lines += _breakdown_section(suite["summary"])
    lines += _timing_section(suite["summary"]) + moving.section(suite["summary"])
    lines += _envelope_section(suite.get("envelope"))
    if "failures" in plots:
        lines += ["", f"![failed scenes]({plots['failures']})"]
    lines += _failed_section(suite["outcomes"])
    return lines + [""]


def markdown(report: dict, plots: dict | None = None) -> str:
    """The report as Markdown."""
    plots = plots or {}
    lines = _header(report)
    if report.get("targets"):
        lines += _targets_section(report["targets"])
    if report.get("step_cost"):
        lines += _step_section(report["step_cost"], plots)
    if report.get("sim_speed"):
        lines += _speed_section(report["sim_speed"])
    if report.get("suite"):
        lines += _suite_section(report["suite"], plots)
    if report.get("planner"):
        lines += planner.section(report["planner"]) + [""]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- writing


def _without_paths(report: dict) -> dict:
    """The report without the runs' base paths (only the failure plot uses them)."""
    suite = report.get("suite")
    if not suite:
        return report
    outcomes = [{k: v for k, v in o.items() if k != "path"} for o in suite["outcomes"]]
    return {**report, "suite": {**suite, "outcomes": outcomes}}


def write_report(report: dict, out: Path) -> dict:
    """Writes plots, REPORT.md and report.json into `out` as one set (all renamed
    into place together, or none: `OutputSet`); returns their paths."""
    out = Path(out)
    plots = {}
    with OutputSet() as files:
        if report.get("step_cost"):
            plot_step_cost(report["step_cost"], files.path(out / "step_cost.png"))
            plots["step_cost"] = "step_cost.png"
        if report.get("suite") and has_failures(report["suite"]["outcomes"]):
            plot_failures(report["suite"]["outcomes"], files.path(out / "failures.png"))
            plots["failures"] = "failures.png"
        files.path(out / "REPORT.md").write_text(markdown(report, plots))
        files.path(out / "report.json").write_text(
            json.dumps(_without_paths(report), indent=2) + "\n")
    return {"markdown": out / "REPORT.md", "json": out / "report.json",
            **{k: out / v for k, v in plots.items()}}
