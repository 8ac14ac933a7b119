"""Optional inputs: the pilot's settings, which a diagram without a pilot leaves
unconnected.

An unconnected input has no value; asking (`HasValue`) at every control step costs
a framework call. The diagram's builder knows which inputs it connected: it tells
each `OptionalInput` once (`connected`), and the step then reads the port or the
default without asking. A system used on its own (a test fixing values in its
context) keeps asking.
"""

from __future__ import annotations


class OptionalInput:
    """A scalar input port and its value when unconnected."""

    __slots__ = ("port", "default", "connected")

    def __init__(self, port, default: float = 1.0):
        self.port = port
        self.default = default
        self.connected: bool | None = None  # None: not told, ask the context

    def value(self, context):
        """The port's value, or `default` when it has none."""
        connected = self.connected
        if connected is None:
            connected = self.port.HasValue(context)
        return self.port.Eval(context)[0] if connected else self.default

    def has_value(self, context) -> bool:
        connected = self.connected
        return self.port.HasValue(context) if connected is None else connected


def optional_inputs(system) -> list[OptionalInput]:
    """The OptionalInputs a system holds as attributes."""
    return [v for v in vars(system).values() if isinstance(v, OptionalInput)]
