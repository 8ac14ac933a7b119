"""The command line: help, a run, shipped scenarios by name, bad input, and no
half-written output on failure."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from mmdrake.tools import cli

ROOT = Path(__file__).resolve().parents[1]
FIG4 = ROOT / "scenarios" / "fig4_no_obstacles.yaml"
FIG5 = ROOT / "scenarios" / "fig5_one_obstacle.yaml"
SHIPPED = {"fig4_no_obstacles", "fig5_one_obstacle", "fig6_two_obstacles",
           "fig7_distance_damping", "pilot_pocket", "pilot_timed"}
ALL_OUTPUTS = {"report.json", "recording.html", "top_view.png", "front_view.png",
               "damping.png", "time_plots.png", "diagram.svg"}


def mmdrake(*args, cwd=None, timeout=120):
    """Runs `python -m mmdrake` in a subprocess (no terminal attached)."""
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run([sys.executable, "-m", "mmdrake", *map(str, args)],
                          cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=env, stdin=subprocess.DEVNULL)


def _files(folder: Path) -> set[str]:
    return {p.name for p in folder.rglob("*") if p.is_file()} if folder.exists() else set()


@pytest.fixture(scope="session")
def default_run(tmp_path_factory):
    """`mmdrake run NAME` with the defaults, in a fresh folder: outputs under
    out/<name>/ there."""
    cwd = tmp_path_factory.mktemp("cli_run")
    proc = mmdrake("run", "fig5_one_obstacle", "--duration", "3", cwd=cwd)
    return cwd, proc


def test_default_run_writes_everything_under_out_name(default_run):
    cwd, proc = default_run
    assert proc.returncode == 0, proc.stderr
    out = cwd / "out" / "fig5_one_obstacle"
    expected = ALL_OUTPUTS if cli_has_dot() else ALL_OUTPUTS - {"diagram.svg"}
    assert _files(cwd) == expected and _files(out) == expected
    report = json.loads((out / "report.json").read_text())
    assert report["scenario"] == "fig5_one_obstacle"
    assert report["status"] == "timeout"
    assert report["simulated_time"] == pytest.approx(3.0, abs=0.02)
    for name in ("top_view", "front_view"):
        assert Image.open(out / f"{name}.png").size == cli_sizes()[name]
    assert "<html" in (out / "recording.html").read_text()[:3000].lower()
    umask = os.umask(0)
    os.umask(umask)
    for name in expected:     # shareable, not the private mode of temporary files
        assert (out / name).stat().st_mode & 0o777 == 0o666 & ~umask, name


def test_summary_names_status_clearance_and_files_and_nothing_else(default_run):
    _, proc = default_run
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("fig5_one_obstacle: timeout at 3.00 s")
    assert "min clearance" in lines[0]
    assert lines[1] == f"outputs in {Path('out') / 'fig5_one_obstacle'}{os.sep}:"
    assert {line.split()[0] for line in lines[2:]} == _files_expected()
    # Not a terminal: no progress bar, no Meshcat URL, no log lines.
    assert proc.stderr == ""
    assert "\r" not in proc.stdout


def cli_has_dot() -> bool:
    from mmdrake.outputs.figures import dot_available
    return dot_available()


def cli_sizes():
    from mmdrake.outputs.figures import SIZES
    return SIZES


def _files_expected():
    return ALL_OUTPUTS if cli_has_dot() else ALL_OUTPUTS - {"diagram.svg"}


def test_help_is_complete(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "run" in text and "COMMAND --help" in text
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    run_parser = cli.build_parser()._subparsers._group_actions[0].choices["run"]
    for action in run_parser._actions:
        for flag in action.option_strings:
            assert flag in text, flag
        if action.help and action.dest != "help":
            assert action.help.split("(")[0].strip()[:30] in " ".join(text.split())
    for name in ALL_OUTPUTS:
        assert name in text
    assert "exit status" in text
    assert "scenarios/" in text and "diagrams/" not in text
    assert "mmdrake run fig7_distance_damping" in text and "--list" in text


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0 and "mmdrake" in capsys.readouterr().out


@pytest.mark.parametrize("args, code, message", [
    (["run", "no/such/file.yaml"], 2, "no/such/file.yaml: no such file"),
    (["run", str(ROOT / "scenarios")], 2, "not a file"),
    (["run", str(FIG4), "--bogus"], 2, "unrecognized arguments: --bogus"),
    (["run", str(FIG4), "--goal", "1", "2", "9"], 2,
     "--goal 1 2 9: z = 9.0 m is out of reach"),
    (["run", str(FIG5), "--goal", "2.4", "2.6", "0.6"], 2, "lies inside obstacle 'pillar'"),
    (["run", str(FIG4), "--goal", "1", "2"], 2, "expected 3 arguments"),
    (["run", str(FIG4), "--duration", "-1"], 2, "--duration -1: must be positive"),
    (["run", str(FIG4), "--duration", "abc"], 2, "expected a number, got 'abc'"),
    (["run", str(FIG4), "--duration", "nan"], 2, "must be a finite number"),
    (["run", str(FIG4), "--duration", "0.001"], 2, "shorter than the control period"),
    (["run", str(FIG4), "--seed", "-3"], 2, "--seed -3: must not be negative"),
    (["run", str(FIG4), "--fps", "0"], 2, "--fps 0: must be a positive number"),
    (["run", str(FIG4), "--poses", "0"], 2, "--poses 0: must be at least 1"),
    (["run", str(FIG4), "--html", "a.html", "--no-html"], 2, "contradict each other"),
    (["run"], 2, "name a scenario: a YAML file or a shipped scenario"),
    (["run", "fig9"], 2, "fig9: no such file, nor a shipped scenario (shipped: "
     "fig4_no_obstacles, fig5_one_obstacle,"),
    (["run", "fig9.yaml"], 2, "fig9.yaml: no such file, nor a shipped scenario"),
    (["run", "--list", "fig4_no_obstacles"], 2, "--list takes no scenario"),
    ([], 2, "required: COMMAND"),
    (["fly"], 2, "invalid choice: 'fly'"),
])
def test_bad_input_is_one_line_and_exit_2(args, code, message, capsys, tmp_path,
                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        rc = cli.main(args)
    except SystemExit as e:          # argparse's usage errors
        rc = e.code
    err = capsys.readouterr().err
    assert rc == code
    assert message in err, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(("mmdrake: error:", "mmdrake run: error:"))
    assert not (tmp_path / "out").exists()      # nothing written


def test_bad_scenario_file_names_file_and_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(FIG4.read_text().replace("duration: 30.0", "duraton: 30.0"))
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"mmdrake: error: {bad}: duraton: unknown field")
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_bad_output_paths_fail_before_the_run(tmp_path, capsys):
    a_file = tmp_path / "taken"
    a_file.write_text("keep me")
    for args in (["--out", str(a_file)], ["--out", str(a_file / "sub")],
                 ["--json", str(tmp_path)], ["--figures", str(a_file)]):
        assert cli.main(["run", str(FIG4), "--no-html", *args]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("mmdrake: error: --") and "Traceback" not in err
    assert a_file.read_text() == "keep me"
    assert _files(tmp_path) == {"taken"}


def _outputs_only(tmp_path, *extra):
    return cli.main(["run", str(FIG4), "--duration", "1", "--out", str(tmp_path),
                     "--no-svg", *extra])


def test_failure_while_writing_leaves_nothing_half_written(tmp_path, monkeypatch, capsys):
    # A first, good run: its files must survive the failed run untouched.
    assert _outputs_only(tmp_path, "--no-html", "-q") == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert set(before) == {"report.json", "top_view.png", "front_view.png",
                           "damping.png", "time_plots.png"}

    from mmdrake.outputs import figures
    real = figures.make_figure

    def failing(name, result, poses=6):
        if name == "time_plots":        # after the report and two figures are drawn
            raise OSError(28, "No space left on device", str(tmp_path / "x"))
        return real(name, result, poses)

    monkeypatch.setattr(figures, "make_figure", failing)
    rc = _outputs_only(tmp_path, "--no-html", "--duration", "2")
    err = capsys.readouterr().err
    assert rc == 1
    assert "No space left on device" in err and "Traceback" not in err
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before          # no temporary file left, nothing replaced


def test_interrupt_during_the_run_writes_nothing(tmp_path, monkeypatch, capsys):
    import mmdrake.sim.session

    def interrupted(built, progress=None, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(mmdrake.sim.session, "simulate", interrupted)
    assert _outputs_only(tmp_path) == 130
    assert "interrupted" in capsys.readouterr().err
    assert _files(tmp_path) == set()


def test_overrides_and_switches(tmp_path, capsys):
    out = tmp_path / "o"
    rc = cli.main(["run", str(FIG4), "--out", str(out), "--goal", "3.0", "2.0", "0.6",
                   "--duration", "2.5", "--seed", "7", "--no-html", "--no-figures",
                   "--no-svg"])
    assert rc == 0
    assert _files(out) == {"report.json"}
    report = json.loads((out / "report.json").read_text())
    assert report["simulated_time"] == pytest.approx(2.5, abs=0.02)
    assert report["seed"] == 7
    assert FIG4.read_text().count("goal: [4.2, 0.8, 0.5]") == 1   # file unchanged
    text = capsys.readouterr().out
    assert text.startswith("fig4_no_obstacles: timeout at 2.50 s")


def test_separate_paths_and_quiet(tmp_path, capsys):
    rc = cli.main(["run", str(FIG4), "--duration", "1", "-q", "--no-svg",
                   "--json", str(tmp_path / "r" / "run.json"),
                   "--html", str(tmp_path / "h" / "run.html"),
                   "--figures", str(tmp_path / "f")])
    assert rc == 0 and capsys.readouterr().out == ""
    assert _files(tmp_path / "r") == {"run.json"}
    assert _files(tmp_path / "h") == {"run.html"}
    assert _files(tmp_path / "f") == {"top_view.png", "front_view.png", "damping.png",
                                      "time_plots.png"}


def test_expect_goal_exit_code(tmp_path):
    base = ["run", str(FIG4), "--out", str(tmp_path), "--no-html", "--no-figures",
            "--no-svg", "-q", "--expect-goal"]
    assert cli.main([*base, "--duration", "1"]) == 1        # timeout
    assert cli.main(base) == 0                              # reaches the goal


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_only_on_a_terminal():
    tty, pipe = _Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = cli.Progress("fig4", stream=stream, delay=0.0)
        bar(1.5, 3.0)
        bar(3.0, 3.0)
        bar.note("writing outputs")
        bar.clear()
    assert pipe.getvalue() == ""
    text = tty.getvalue()
    assert "fig4 [" + "#" * 15 + "-" * 15 + "]" in text
    assert "#" * 30 in text and "3.0/3.0 s" in text
    assert text.endswith("\r\033[K")           # the bar is cleared at the end
    assert not cli.Progress("x", enabled=False, stream=_Tty()).enabled
    quick = _Tty()
    bar = cli.Progress("fig4", stream=quick, delay=60.0)    # a short run: no bar
    bar(3.0, 3.0)
    bar.clear()
    assert quick.getvalue() == ""


def test_subcommand_hook_is_kept():
    assert cli._SUBCOMMAND_MODULES == ("mmdrake.tools.symbolic", "mmdrake.tools.bench")


def test_list_names_each_shipped_scenario_and_its_description(capsys):
    assert cli.main(["run", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert {line.split()[0] for line in lines} == SHIPPED
    assert "fig4_no_obstacles      Cameron et al. 1993, figure 4: no obstacles" in lines[0]


def test_shipped_scenario_by_name_with_or_without_yaml(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for name in ("fig4_no_obstacles", "fig4_no_obstacles.yaml"):
        assert cli.main(["run", name, "--duration", "1", "--no-html", "--no-figures",
                         "--no-svg", "-q"]) == 0, capsys.readouterr().err
        assert _files(tmp_path / "out" / "fig4_no_obstacles") == {"report.json"}
        shutil.rmtree(tmp_path / "out")


def test_a_path_wins_over_a_shipped_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    local = FIG4.read_text().replace("name: fig4_no_obstacles", "name: my_fig4")
    Path("fig4_no_obstacles.yaml").write_text(local)
    assert cli.main(["run", "fig4_no_obstacles.yaml", "--duration", "1", "--no-html",
                     "--no-figures", "--no-svg", "-q"]) == 0, capsys.readouterr().err
    assert _files(tmp_path / "out") == {"report.json"}
    assert (tmp_path / "out" / "my_fig4" / "report.json").is_file()


def test_python_dash_m_is_the_command(tmp_path):
    proc = mmdrake("--version", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.startswith("mmdrake ")
