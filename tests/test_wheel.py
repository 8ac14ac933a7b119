"""The wheel on its own: it builds offline, holds the model and the scenarios, and once
installed alone (no editable install, no repository on the path) runs a shipped
scenario by name from any folder."""

from __future__ import annotations

import importlib.metadata
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = {"fig4_no_obstacles", "fig5_one_obstacle", "fig6_two_obstacles",
             "fig7_distance_damping", "pilot_pocket", "pilot_timed"}
MIN_SETUPTOOLS = 77       # pyproject.toml's build requirement


def _setuptools_version() -> str | None:
    try:
        return importlib.metadata.version("setuptools")
    except importlib.metadata.PackageNotFoundError:
        return None


def _run(cmd, *, cwd, env=None, timeout=120):
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the sources the package needs (none of the
    repository's build/ or egg-info can leak in), with no index and no download."""
    found = _setuptools_version()
    if found is None or int(found.split(".")[0]) < MIN_SETUPTOOLS:
        pytest.fail(f"building the wheel needs setuptools>={MIN_SETUPTOOLS} in this "
                    f"environment (found {found or 'none'}): pip install -e '.[test]' "
                    f"(make env) installs it")
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "mmdrake", src / "mmdrake",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    dist = tmp_path_factory.mktemp("dist")
    proc = _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                 "--no-build-isolation", "--no-index", "--no-cache-dir",
                 "--disable-pip-version-check", "-w", dist, src], cwd=src)
    if proc.returncode != 0:
        pytest.fail("pip wheel failed:\n" + (proc.stderr or proc.stdout)[-3000:])
    (built,) = dist.glob("mmdrake-*.whl")
    return built


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> tuple[Path, dict]:
    """The wheel installed alone in a scratch folder, and the environment that puts
    that folder (and nothing of the repository) first on the path."""
    scratch = tmp_path_factory.mktemp("site")
    proc = _run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                 "--no-index", "--no-cache-dir", "--disable-pip-version-check",
                 "--target", scratch, wheel], cwd=scratch)
    assert proc.returncode == 0, proc.stderr
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "MMDRAKE_MODELS")}
    env.update(PYTHONPATH=str(scratch), PYTHONNOUSERSITE="1", PYTHONWARNINGS="ignore")
    return scratch, env


def test_wheel_holds_the_model_the_scenarios_and_the_command(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = next(z.read(n).decode() for n in names
                            if n.endswith(".dist-info/entry_points.txt"))
    assert {"mmdrake/models/mrv2_a251.urdf", "mmdrake/models/package.xml",
            "mmdrake/__main__.py", "mmdrake/resources.py"} <= names
    shipped = {n.removeprefix("mmdrake/scenarios/").removesuffix(".yaml")
               for n in names if n.startswith("mmdrake/scenarios/")}
    assert shipped == SCENARIOS
    assert not any(n.startswith(("tests/", "bench/", "examples/")) for n in names)
    assert "mmdrake = mmdrake.__main__:main" in entry_points


def test_installed_wheel_runs_a_shipped_scenario_by_name(installed, tmp_path):
    _, env = installed
    proc = _run([sys.executable, "-m", "mmdrake", "run", "fig4_no_obstacles",
                 "--no-html", "--no-figures", "--no-svg", "--duration", "2"],
                cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("fig4_no_obstacles: timeout at 2.00 s")
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")
            if p.is_file()] == ["out/fig4_no_obstacles/report.json"]
    report = json.loads((tmp_path / "out" / "fig4_no_obstacles" / "report.json")
                        .read_text())
    assert report["scenario"] == "fig4_no_obstacles"
    assert report["simulated_time"] == pytest.approx(2.0, abs=0.02)


# Imports every module of the installed package, then names where each mmdrake
# module and data folder came from: a module missing from the wheel would be found
# in the repository by its editable install, and show up here.
_ORIGINS = """
import json, pkgutil, sys
import mmdrake
for info in pkgutil.walk_packages(mmdrake.__path__, "mmdrake."):
    __import__(info.name)
from mmdrake.core.robot import models_dir
from mmdrake.resources import shipped_scenarios
paths = [str(models_dir()), *map(str, shipped_scenarios().values())]
for name, module in sys.modules.items():
    if name == "mmdrake" or name.startswith("mmdrake."):
        paths.append(getattr(module, "__file__", None) or list(module.__path__)[0])
print(json.dumps(paths))
"""


def test_installed_wheel_uses_only_its_own_files(installed, tmp_path):
    scratch, env = installed
    proc = _run([sys.executable, "-c", _ORIGINS], cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    paths = [Path(p).resolve() for p in json.loads(proc.stdout)]
    assert len(paths) > 20
    outside = [str(p) for p in paths if not p.is_relative_to(scratch.resolve())]
    assert outside == []


def test_installed_command_lists_the_shipped_scenarios(installed, tmp_path):
    scratch, env = installed
    proc = _run([scratch / "bin" / "mmdrake", "run", "--list"], cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert {line.split()[0] for line in proc.stdout.splitlines()} == SCENARIOS
