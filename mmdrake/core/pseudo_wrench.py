"""Pseudo-wrenches: the common output of every motor schema (paper section 4).

A schema's output is a bundle of pseudo-wrenches, each acting on one body of the
robot at a point fixed in that body, with a force and a torque in the world frame,
plus one steering pseudo-torque for the synchro-drive wheels (4.1, 4.2). MoveRobot
sums bundles linearly and maps each wrench to joint pseudo-torques by tau = J^T f
(eq. 3).

The bundle stores its wrenches as arrays (one row a wrench) so that a schema with
many obstacles costs one allocation, not one Python object per wrench; iterate it
to get `PseudoWrench` rows. Each row names its source (for example the obstacle it
comes from), so one avoid-static-obstacle system keeps every obstacle's
contribution separate, as the paper's independent agents.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from types import MappingProxyType

import numpy as np


@dataclasses.dataclass(frozen=True)
class PseudoWrench:
    """One pseudo-wrench: `force` and `torque` (world frame) on `body` at `p_BP`."""

    body: int
    p_BP: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    source: str = ""


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


_EMPTY_ROWS = (_read_only(np.zeros(0, dtype=np.int64)), _read_only(np.zeros((0, 3))),
               _read_only(np.zeros((0, 3))), _read_only(np.zeros((0, 3))))


class PseudoWrenches:
    """A schema's output: pseudo-wrenches, a steering pseudo-torque, a halt flag.

    body: (n,) body indices into the MultibodyPlant.
    p_BP: (n, 3) points of application, each in its body's frame (m).
    force: (n, 3) pseudo-forces, world frame.
    torque: (n, 3) pseudo-torques, world frame.
    source: n labels, who made each wrench ("goal", "obstacle:<name>", ...).
    steer: the steering pseudo-torque on the wheels (paper 4.1: summed over schemas).
    steer_by_source: the same steering torque split by source.
    halt: True when the schema decides the robot must stop (goal reached, 4 step 1).
    """

    __slots__ = ("body", "p_BP", "force", "torque", "source", "steer",
                 "steer_by_source", "halt")

    def __init__(self, body=(), p_BP=(), force=(), torque=(), source=(),
                 steer: float = 0.0, steer_by_source: dict | None = None,
                 halt: bool = False):
        if not (len(body) or len(p_BP) or len(force) or len(torque)):
            self.body, self.p_BP, self.force, self.torque = _EMPTY_ROWS
            self.source = ()
            n = 0
        else:
            self.body = np.asarray(body, dtype=np.int64).reshape(-1)
            n = self.body.size
            self.p_BP = np.asarray(p_BP, dtype=float).reshape(n, 3)
            self.force = np.asarray(force, dtype=float).reshape(n, 3)
            self.torque = np.asarray(torque, dtype=float).reshape(n, 3)
            self.source = list(source) if len(source) else [""] * n
        if len(self.source) != n:
            raise ValueError(f"{len(self.source)} sources for {n} wrenches")
        self.steer = float(steer)
        self.steer_by_source = dict(steer_by_source or {})
        self.halt = bool(halt)

    @classmethod
    def of(cls, body: np.ndarray, p_BP: np.ndarray, force: np.ndarray,
           torque: np.ndarray, source, steer: float = 0.0,
           steer_by_source=None, halt: bool = False) -> PseudoWrenches:
        """A bundle from arrays already in form: body (n,) int64, p_BP, force and
        torque (n, 3) float, n sources; nothing is copied or checked (a schema's
        step: use the constructor elsewhere)."""
        w = cls.__new__(cls)
        w.body, w.p_BP, w.force, w.torque, w.source = body, p_BP, force, torque, source
        w.steer = steer
        w.steer_by_source = _NO_STEER if steer_by_source is None else steer_by_source
        w.halt = halt
        return w

    def __deepcopy__(self, memo) -> PseudoWrenches:
        """The bundle itself: bundles are read-only, and a context's Clone (which
        deep-copies its abstract values) then shares them."""
        return self

    def __len__(self) -> int:
        return self.body.size

    def __iter__(self) -> Iterator[PseudoWrench]:
        for i in range(len(self)):
            yield PseudoWrench(int(self.body[i]), self.p_BP[i], self.force[i],
                               self.torque[i], self.source[i])

    def __repr__(self) -> str:
        return (f"PseudoWrenches({len(self)} wrenches, steer={self.steer:.4g}, "
                f"halt={self.halt})")

    @staticmethod
    def concatenate(bundles: list[PseudoWrenches]) -> PseudoWrenches:
        """The linear sum of several schemas' outputs (paper 4.2)."""
        live = [b for b in bundles if len(b) or b.steer or b.halt]
        if len(live) <= 1:
            return live[0] if live else NO_WRENCHES
        bundles = live
        steer_by_source: dict[str, float] = {}
        for b in bundles:
            for k, v in b.steer_by_source.items():
                steer_by_source[k] = steer_by_source.get(k, 0.0) + v
        return PseudoWrenches(
            body=np.concatenate([b.body for b in bundles]),
            p_BP=np.concatenate([b.p_BP for b in bundles]),
            force=np.concatenate([b.force for b in bundles]),
            torque=np.concatenate([b.torque for b in bundles]),
            source=[s for b in bundles for s in b.source],
            steer=sum(b.steer for b in bundles),
            steer_by_source=steer_by_source,
            halt=any(b.halt for b in bundles),
        )


_NO_STEER = MappingProxyType({})
NO_WRENCHES = PseudoWrenches()
NO_WRENCHES.steer_by_source = _NO_STEER
"""The empty bundle, shared: what a schema with nothing to say outputs (treat it, like
every bundle a port holds, as read-only)."""
HALT = PseudoWrenches(halt=True)
HALT.steer_by_source = _NO_STEER
"""The empty bundle that halts the robot (4, step 1), shared."""


def rows(*values) -> np.ndarray:
    """A read-only (n, 3) array of the given rows: a schema's constant part."""
    return _read_only(np.array(values, dtype=float).reshape(-1, 3))


def bodies(*indices) -> np.ndarray:
    """A read-only (n,) int64 array of body indices."""
    return _read_only(np.array(indices, dtype=np.int64))
