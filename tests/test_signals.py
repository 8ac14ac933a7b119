"""SIGINT and SIGTERM at any moment: exit 130 / 143, one line, nothing left behind.

Each case starts the command in a subprocess, waits until it has installed its
handlers (Linux's /proc/PID/status lists the signals caught: the first thing the
command does, before its imports), and sends the signal a set delay later, during
the imports; or it waits for a marker file and sends it during the run (a slowed
simulation) or during the writing of the outputs (a slow fake figure), so the
moment is certain on a machine of any speed. The previous outputs in --out stay as
they were, no temporary file is left, and an --out that did not exist is not made.
"""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FIG4 = ROOT / "scenarios" / "fig4_no_obstacles.yaml"
CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(),
                                reason="needs Linux's /proc")


def _catches(pid: int, signum: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(line.split()[1] for line in status.splitlines()
                if line.startswith("SigCgt:"))
    return bool(int(mask, 16) & (1 << (signum - 1)))


def _start(args, cwd, code=None):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    command = [sys.executable, "-m", "mmdrake", *args] if code is None else \
        [sys.executable, "-c", code, *args]
    return subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _interrupt(proc, signum, delay: float, ready=None):
    """Sends `signum` `delay` s after the handlers are in (or `ready()` is true)."""
    deadline = time.monotonic() + 60
    while not (ready() if ready else _catches(proc.pid, signal.SIGTERM)):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the command never got ready"
        time.sleep(0.002)
    time.sleep(delay)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    return proc.returncode, err


def _check(rc, err, signum, out_dir: Path, before: dict | None):
    assert rc == CODES[signum], err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("mmdrake: interrupted ("), err
    if before is None:
        assert not out_dir.exists(), sorted(out_dir.iterdir())
    else:
        assert {p.name: p.read_bytes() for p in out_dir.iterdir()} == before


def _previous_outputs(out_dir: Path) -> dict:
    out_dir.mkdir()
    (out_dir / "report.json").write_text('{"previous": true}\n')
    (out_dir / "top_view.png").write_bytes(b"previous png")
    return {p.name: p.read_bytes() for p in out_dir.iterdir()}


@pytest.mark.parametrize("signum, delay", [
    (signal.SIGINT, 0.0), (signal.SIGTERM, 0.05), (signal.SIGINT, 0.5),
    (signal.SIGTERM, 1.2)], ids=["int-at-once", "term-0.05s", "int-0.5s", "term-1.2s"])
def test_a_signal_during_the_imports(signum, delay, tmp_path):
    out = tmp_path / ("fresh" if delay < 0.1 else "kept")
    before = None if delay < 0.1 else _previous_outputs(out)
    proc = _start(["run", str(FIG4), "--out", str(out), "--duration", "20",
                   "--no-html"], tmp_path)
    rc, err = _interrupt(proc, signum, delay)
    _check(rc, err, signum, out, before)


_HEAVY = ("numpy", "pydrake")


def _imported(pid: int) -> set[str]:
    """Which of numpy and pydrake the process has loaded (its mapped libraries)."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return set(_HEAVY)
    return {m for m in _HEAVY if m in maps}


def _signal_at_first_catch(proc, signum) -> bool:
    """Sends `signum` as soon as the command catches SIGTERM; true if it had not
    loaded numpy or pydrake yet."""
    deadline = time.monotonic() + 60
    while not _catches(proc.pid, signal.SIGTERM):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the command never got ready"
    early = not _imported(proc.pid)
    proc.send_signal(signum)
    return early


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_the_moment_the_handlers_are_in(signum, tmp_path):
    """Each trial sends the signal the moment the command catches it: every trial
    ends in one line, and one at least lands before numpy and pydrake are loaded
    (a window of a tenth of a second of the command's own time, however loaded the
    machine; the trial is told by the libraries mapped when the signal is sent)."""
    early = 0
    for trial in range(10):
        out = tmp_path / f"fresh{trial}"
        proc = _start(["run", str(FIG4), "--out", str(out), "--duration", "20",
                       "--no-html"], tmp_path)
        early += _signal_at_first_catch(proc, signum)
        _, err = proc.communicate(timeout=60)
        _check(proc.returncode, err, signum, out, None)
        if early:
            break
    assert early, "no trial's signal landed before the imports"


# The console script's own lines (pyproject's [project.scripts] entry) or `python -m
# mmdrake`, with the signal raised at the first import of `sys.argv[2]`: where a
# signal arriving during the command line's own imports lands, at a certain moment.
_TRAPPED = textwrap.dedent("""
    import importlib, runpy, signal, sys, tomllib
    from pathlib import Path
    entry, trap, signum, root = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    class Trap:
        def find_spec(self, name, path=None, target=None):
            if name == trap:
                sys.meta_path.remove(self)
                signal.raise_signal(signum)
    sys.meta_path.insert(0, Trap())
    sys.argv = ["mmdrake", *sys.argv[5:]]
    if entry == "-m":
        runpy.run_module("mmdrake", run_name="__main__", alter_sys=True)
    script = tomllib.loads(Path(root, "pyproject.toml").read_text())["project"]
    module, _, function = script["scripts"]["mmdrake"].partition(":")
    sys.exit(getattr(importlib.import_module(module), function)())
""")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("trap", ["mmdrake.tools", "mmdrake.tools.run_parser"])
@pytest.mark.parametrize("entry", ["script", "-m"])
def test_a_signal_during_the_command_lines_imports(entry, trap, signum, tmp_path):
    """The entry's first lines catch the signals, before it imports the command line
    (and through it numpy and pydrake)."""
    out = tmp_path / "fresh"
    proc = _start([entry, trap, str(int(signum)), str(ROOT), "run", str(FIG4),
                   "--out", str(out), "--no-html"], tmp_path, code=_TRAPPED)
    _, err = proc.communicate(timeout=60)
    _check(proc.returncode, err, signum, out, None)
    assert "pydrake" not in err


def test_the_console_script_enters_through_the_first_lines():
    """`mmdrake` (pyproject's script) and `python -m mmdrake` are the same entry."""
    import tomllib

    import mmdrake.__main__ as entry

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts == {"mmdrake": "mmdrake.__main__:main"}
    head = (ROOT / "mmdrake" / "__main__.py").read_text().split("def main", 1)[0]
    assert "from mmdrake" not in head and "import mmdrake" not in head
    assert callable(entry.main)


_SLOW_RUN = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from mmdrake.tools import cli
    from mmdrake.sim import session
    real = session.simulate
    def slow(built, *, progress=None, **kw):
        def tick(t, duration):
            Path(sys.argv[1]).touch()
            time.sleep(0.05)
            if progress is not None:
                progress(t, duration)
        return real(built, progress=tick, **kw)
    session.simulate = slow
    sys.exit(cli.main(sys.argv[2:]))
""")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_the_run(signum, tmp_path):
    out = tmp_path / "kept"
    before = _previous_outputs(out)
    marker = tmp_path / "running"
    proc = _start([str(marker), "run", str(FIG4), "--out", str(out), "--duration",
                   "20", "--no-html"], tmp_path, code=_SLOW_RUN)
    rc, err = _interrupt(proc, signum, 0.1, ready=marker.exists)
    _check(rc, err, signum, out, before)


_SLOW_FIGURE = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from mmdrake.tools import cli
    from mmdrake.outputs import figures
    real = figures.render_png
    def slow(fig, path):
        real(fig, path)
        Path(sys.argv[1]).touch()
        time.sleep(30)
    figures.render_png = slow
    sys.exit(cli.main(sys.argv[2:]))
""")


def _signal_at_marker(tmp_path, signum, fresh, out, argv, code):
    """Runs `argv` (with `--out out`) under `code`, which touches a marker at the
    moment to interrupt; signals then and checks what is left in `out`."""
    before = None
    if not fresh:
        out.parent.mkdir()
        before = _previous_outputs(out)
    marker = tmp_path / "marker"
    proc = _start([str(marker), *argv, "--out", str(out)], tmp_path, code=code)
    rc, err = _interrupt(proc, signum, 0.0, ready=marker.exists)
    _check(rc, err, signum, out, before)
    if fresh:
        assert not out.parent.exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("fresh", [False, True], ids=["over-previous", "new-folder"])
def test_a_signal_while_writing_the_outputs(signum, fresh, tmp_path):
    _signal_at_marker(tmp_path, signum, fresh, tmp_path / "out" / "run",
                      ["run", str(FIG4), "--duration", "1", "--no-html", "--no-svg"],
                      _SLOW_FIGURE)


_SLOW_BENCH = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from mmdrake.tools import cli
    from mmdrake.tools.bench import run
    def slow(*args, **kw):
        Path(sys.argv[1]).touch()
        time.sleep(60)
    run.step_cost = slow
    sys.exit(cli.main(sys.argv[2:]))
""")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("fresh", [False, True], ids=["over-previous", "new-folder"])
def test_a_signal_during_the_bench(signum, fresh, tmp_path):
    """`mmdrake bench` makes its --out only to write the report in it."""
    _signal_at_marker(tmp_path, signum, fresh, tmp_path / "out" / "bench",
                      ["bench", "--only", "step", "speed"], _SLOW_BENCH)


def test_a_signal_during_the_renames_waits_until_the_whole_set_is_in_place(
        tmp_path, monkeypatch):
    """The renames of an OutputSet are one step: an interrupt arriving among them is
    raised once every file is in place."""
    from mmdrake.outputs import files
    from mmdrake.tools import signals

    real = files.os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 1:
            signal.raise_signal(signal.SIGTERM)
        real(src, dst)

    monkeypatch.setattr(files.os, "replace", replace)
    previous = signals.install()
    try:
        with pytest.raises(signals.Interrupted):
            with files.OutputSet() as out:
                for name in ("a.txt", "b.txt", "c.txt"):
                    out.path(tmp_path / "new" / name).write_text(name)
    finally:
        signals.restore(previous)
    assert len(calls) == 3
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["a.txt", "b.txt",
                                                                    "c.txt"]


def test_the_bench_report_is_written_as_one_set(tmp_path, monkeypatch):
    """An interrupt while the bench writes its report leaves neither its plots nor
    the folder made for them."""
    from mmdrake.tools.bench import report

    def plot(rows, path):
        Path(path).write_bytes(b"png")

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "plot_step_cost", plot)
    monkeypatch.setattr(report, "markdown", interrupted)
    out = tmp_path / "out" / "bench"
    with pytest.raises(KeyboardInterrupt):
        report.write_report({"step_cost": [{"obstacles": 0}]}, out)
    assert list(tmp_path.iterdir()) == []
