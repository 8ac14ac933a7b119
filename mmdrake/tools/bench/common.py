"""What every part of the benchmark shares: its error, the machine's description and
the progress line."""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path

# The variant `--dynamics` adds: the dynamic mode (issue 20); with it the speed part
# also times the paper runs in dynamic mode.
DYNAMIC_VARIANT = "dynamics"


class BenchError(Exception):
    """A bad benchmark request, reported as one line."""


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _cpu() -> str:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return cpu


def _commit() -> str | None:
    """The short commit of this source tree, "+modified" when tracked files changed."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
            cwd=here, timeout=5).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    try:
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
            text=True, cwd=here, timeout=5).stdout.strip()
        if commit and dirty:
            commit += "+modified"
    except (OSError, subprocess.SubprocessError):
        pass
    return commit


def load_average() -> float | None:
    """The 1-minute load average (other jobs slow every timing), None where unknown."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def machine_info() -> dict:
    """What ran the benchmark: CPU, cores, OS, versions, date and commit."""
    return {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "cpu": _cpu(), "cores": os.cpu_count(), "load_average_1min": load_average(),
        "platform": platform.platform(), "python": platform.python_version(),
        "versions": {n: _version(n) for n in ("mmdrake", "drake", "numpy", "dask",
                                              "distributed", "matplotlib")},
        "commit": _commit(),
    }


class Progress:
    """One updating line on stderr when it is a terminal, nothing otherwise."""

    def __init__(self, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled

    def __call__(self, text: str):
        if self.enabled:
            sys.stderr.write(f"\r\033[K{text}")
            sys.stderr.flush()

    def done(self):
        if self.enabled:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
