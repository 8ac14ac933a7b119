"""Writing outputs safely: to temporary files beside the targets, then renames.

`OutputSet` writes several files as one: each to a temporary file, all renamed
when every one is written, with SIGINT and SIGTERM held off during the renames (so
an interrupt replaces the whole set or none of it). A failure or an interrupt
before then removes the temporary files and the folders made for them: a run that
fails half-way leaves no half-written file, no empty folder, and the previous
run's files untouched.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import tempfile
import threading
from pathlib import Path

_HELD = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def signals_held():
    """SIGINT and SIGTERM wait until the block ends, then arrive as usual.

    Their handlers only take note meanwhile (in whichever thread the signal lands,
    Python runs its handlers in the main thread). Elsewhere than in the main
    thread, where handlers cannot be set, the block holds nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum))
                for s in _HELD}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        for s in dict.fromkeys(pending):
            signal.raise_signal(s)


class OutputSet:
    """A set of files written together (see the module docstring): `path(target)`
    gives the temporary file to write for `target`; leaving the block renames them
    all, or, on an exception, removes them."""

    def __init__(self):
        self._temps: dict[Path, Path] = {}
        self._made: list[Path] = []  # folders made here, deepest last
        self.committed = False  # every file renamed into place

    def __enter__(self) -> OutputSet:
        return self

    def path(self, target: str | Path) -> Path:
        target = Path(target)
        with signals_held():  # nothing made goes unrecorded
            missing = []
            folder = target.parent
            while not folder.exists() and folder != folder.parent:
                missing.append(folder)
                folder = folder.parent
            target.parent.mkdir(parents=True, exist_ok=True)
            self._made.extend(reversed(missing))
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.",
                                       suffix=target.suffix or ".tmp", dir=target.parent)
            os.close(fd)
            self._temps[target] = Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are to be shared
        return Path(tmp)

    def _discard(self):
        for tmp in self._temps.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        for folder in reversed(self._made):
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty

    def __exit__(self, kind, value, traceback):
        if kind is not None:
            with signals_held():
                self._discard()
            return False
        with signals_held():
            done = []
            try:
                for target, tmp in self._temps.items():
                    os.replace(tmp, target)
                    done.append(target)
                self.committed = True
            except OSError as e:
                for target in done:  # those renamed stay: the others go
                    self._temps.pop(target)
                self._discard()
                raise OSError(e.errno, e.strerror, str(target)) from None
        return False


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yields a temporary path; on success it is renamed to `path`, else removed."""
    with OutputSet() as out:
        yield out.path(path)


def write_text(path: str | Path, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | Path, data) -> Path:
    return write_text(path, json.dumps(data, indent=2, sort_keys=False) + "\n")
