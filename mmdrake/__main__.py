"""`mmdrake` (the console script) and `python -m mmdrake`: the command's first lines.

`main` catches SIGINT and SIGTERM before it imports anything else (the command
line, numpy, pydrake): a signal this early prints the command's one line and
exits 130 or 143 at once, with nothing to clean up; `mmdrake.tools.signals` takes
over when `mmdrake.tools.cli.main` starts. Only Python's own start-up, before this
module runs, is not covered.
"""

import os
import signal
import sys

_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}  # as mmdrake.tools.signals


def _exit_at_once(signum, frame):
    lead = "\n" if signum == signal.SIGINT and sys.stderr.isatty() else ""  # past ^C
    sys.stderr.write(f"{lead}mmdrake: interrupted ({signal.Signals(signum).name}); "
                     "no output written\n")
    sys.stderr.flush()
    os._exit(_CODES[signum])


def main() -> int:
    """The command: early handlers, then the command line's own (`tools.cli.main`)."""
    for s in _CODES:  # SIGTERM last: once it is caught, both are
        signal.signal(s, _exit_at_once)
    from mmdrake.tools.cli import main as command

    try:
        return command()
    finally:
        for s in _CODES:  # the command is ending: no more interrupts
            signal.signal(s, signal.SIG_IGN)


if __name__ == "__main__":
    sys.exit(main())
