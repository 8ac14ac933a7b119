"""Real-time factors of the paper runs: each paper scenario without and with the HTML
recording (`mmdrake.sim.recording`)."""

from __future__ import annotations

import dataclasses
import statistics
import tempfile
import time
from pathlib import Path

from mmdrake.resources import shipped_scenarios


def paper_scenarios() -> list[Path]:
    """The paper's figure scenarios (fig*), in name order."""
    return [p for name, p in shipped_scenarios().items() if name.startswith("fig")]


def _recorded(built) -> tuple:
    """Simulates `built` while recording it; returns the result, the export time (s)
    and the size of the HTML file (bytes)."""
    from mmdrake.outputs.files import write_text
    from mmdrake.sim import recording
    from mmdrake.sim.session import simulate

    recorder = recording.Recorder(built)
    recorder.start()
    result = simulate(built)
    t0 = time.perf_counter()
    html = recorder.finish(result)
    with tempfile.TemporaryDirectory(prefix="mmdrake_bench_") as folder:
        path = write_text(Path(folder) / "recording.html", html)
        size = path.stat().st_size
    return result, time.perf_counter() - t0, size


def _simulate_once(path: Path, record: bool, dynamic: bool = False) -> dict:
    """One run of the scenario at `path`: its wall time, with the recording's export
    when `record`, in dynamic mode (at its default plant step) when `dynamic`."""
    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.loading import load_scenario
    from mmdrake.sim.session import simulate

    s = load_scenario(path)
    if dynamic:
        s = dataclasses.replace(s, dynamics=dataclasses.replace(s.dynamics, enabled=True))
    out = {"scenario": s.name, "recording": record}
    if not record:
        built = build_diagram(s, source=str(path))
        result = simulate(built)
        out.update(wall_s=result.report["wall_time"], total_s=result.report["wall_time"])
    else:
        from mmdrake.sim import recording

        built = build_diagram(s, meshcat=recording.make_meshcat(), source=str(path))
        result, export, size = _recorded(built)
        out.update(wall_s=result.report["wall_time"],
                   total_s=result.report["wall_time"] + export, html_bytes=size)
    out["status"] = result.status
    out["simulated_s"] = result.report["simulated_time"]
    out["steps"] = result.report["steps"]
    built.release()
    return out


def _speed_columns(path: Path, record: bool, repeats: int, dynamic: bool = False) -> dict:
    """The row's columns for one mode (plain, recording or dynamic): medians of
    `repeats` runs."""
    runs = [_simulate_once(path, record, dynamic) for _ in range(repeats)]
    wall = statistics.median(r["wall_s"] for r in runs)
    total = statistics.median(r["total_s"] for r in runs)
    sim = runs[0]["simulated_s"]
    if dynamic:
        return {"dynamic_status": runs[0]["status"], "dynamic_simulated_s": sim,
                "dynamic_wall_s": wall, "dynamic_rtf": sim / wall if wall > 0 else None}
    key = "recording" if record else "plain"
    row = {"status": runs[0]["status"], "simulated_s": sim, "steps": runs[0]["steps"],
           f"{key}_wall_s": wall, f"{key}_rtf": sim / wall if wall > 0 else None}
    if record:
        row["recording_total_s"] = total
        row["recording_rtf_with_export"] = sim / total if total > 0 else None
        row["html_bytes"] = runs[0]["html_bytes"]
    return row


def sim_speed(paths=None, *, repeats: int = 3, recording: bool = True,
              dynamic: bool = False, progress=None) -> list[dict]:
    """Real-time factor of each paper scenario (median of `repeats` runs each),
    without and (when `recording`) with the HTML recording, and (when `dynamic`)
    in dynamic mode without recording."""
    paths = paper_scenarios() if paths is None else [Path(p) for p in paths]
    rows = []
    for i, path in enumerate(paths):
        if progress:
            progress(f"simulation speed: {path.stem} ({i + 1}/{len(paths)})")
        row = {"scenario": path.stem}
        for record in ((False, True) if recording else (False,)):
            row.update(_speed_columns(path, record, repeats))
        if dynamic:
            row.update(_speed_columns(path, False, repeats, dynamic=True))
        rows.append(row)
    return rows
