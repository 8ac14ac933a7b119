"""SIGINT and SIGTERM at any moment: exit 130 or 143 and one line, no traceback.

`mmdrake/__main__.py` catches both signals at the command's first line (exit at
once, with this module's line); `install`, the first thing `tools.cli.main` does,
before it imports pydrake (which takes a second or more), takes over: from then on
either signal raises `Interrupted` (a KeyboardInterrupt) in the main thread, which
unwinds through the outputs' clean-up (`mmdrake.outputs.files.OutputSet`) to the
command's one line; any other exception after a signal is reported as the
interrupt (`received`).
This module imports nothing heavy.
"""

from __future__ import annotations

import signal
import sys

EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


class Interrupted(KeyboardInterrupt):
    """The run was interrupted by `signum`."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_received: list[int] = []


def _raise(signum, frame):
    _received.append(signum)
    raise Interrupted(signum)


def install() -> dict:
    """Makes SIGINT and SIGTERM raise Interrupted; returns the handlers replaced."""
    _received.clear()
    return {s: signal.signal(s, _raise) for s in EXIT_CODES}


def received() -> Interrupted | None:
    """The first signal since `install`, as an Interrupted, or None. A C extension
    running Python code may turn the Interrupted raised in it into an exception of
    its own (an ImportError, a ValueError): the command asks this to tell."""
    return Interrupted(_received[0]) if _received else None


def restore(previous: dict) -> None:
    for s, handler in previous.items():
        signal.signal(s, handler)


def ignore() -> None:
    """No more interrupts: the command is already ending."""
    for s in EXIT_CODES:
        signal.signal(s, signal.SIG_IGN)


def report(e: KeyboardInterrupt, what: str = "no output written") -> int:
    """Prints the one line for an interrupt and returns its exit status."""
    signum = getattr(e, "signum", signal.SIGINT)
    name = signal.Signals(signum).name
    lead = "\n" if signum == signal.SIGINT and sys.stderr.isatty() else ""  # past ^C
    print(f"{lead}mmdrake: interrupted ({name}); {what}", file=sys.stderr)
    return EXIT_CODES.get(signum, 130)
