"""A one-line progress bar for long runs, shown only on an interactive terminal."""

from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar on stderr, only when stderr is a terminal.

    It appears only once a run has taken `delay` seconds, so short runs just print
    their summary.
    """

    WIDTH = 30

    def __init__(self, label: str, enabled: bool | None = None, stream=None,
                 delay: float = 0.3):
        self.stream = stream or sys.stderr
        if enabled is None:
            enabled = _is_tty(self.stream)
        self.enabled = enabled
        self.label = label
        self._shown = False
        self._start = time.perf_counter()
        self.delay = delay

    def __call__(self, t: float, duration: float) -> None:
        if not self.enabled:
            return
        if not self._shown and time.perf_counter() - self._start < self.delay:
            return
        frac = 0.0 if duration <= 0 else min(1.0, max(0.0, t / duration))
        filled = int(round(frac * self.WIDTH))
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        wall = time.perf_counter() - self._start
        self.stream.write(f"\r\033[K{self.label} [{bar}] {t:5.1f}/{duration:.1f} s "
                          f"simulated, {wall:.1f} s")
        self.stream.flush()
        self._shown = True

    def note(self, text: str) -> None:
        """Replaces the bar with a short status (for example 'writing figures')."""
        if self.enabled and (self._shown
                             or time.perf_counter() - self._start >= self.delay):
            self.stream.write(f"\r\033[K{self.label}: {text}")
            self.stream.flush()
            self._shown = True

    def clear(self) -> None:
        if self.enabled and self._shown:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._shown = False


def _is_tty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
