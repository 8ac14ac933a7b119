"""The dynamic run's measures: efforts, rate tracking and contact forces (the run
report's `dynamics` object, the effort panel of time_plots.png).

Efforts and rate errors come from a VectorLogSink that logs, at every plant step,
the actuation the controller asked for, the actuation the plant applied (after its
effort limits) and each joint's velocity error; it is summarized after the run
(`effort_summary`). Contact forces are read by `ContactMeter` every control period.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem


class ContactMeter(LeafSystem):
    """The peak contact force of each pair in contact, every control period.

    .. pydrake_system::

        name: ContactMeter
        input_ports:
        - contact_results
        output_ports:

    `contact_results`: the plant's. Pairs are named by geometry (a robot part, an
    obstacle's name). The peak is the largest force magnitude (normal and
    friction, N) over the sampled instants.
    """

    def __init__(self, period: float, geometry_names: dict):
        super().__init__()
        self._names = dict(geometry_names)
        self._input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareInitializationPublishEvent(lambda context: self.reset())
        self.DeclarePeriodicPublishEvent(period, 0.0, self._measure)
        self.reset()

    def reset(self):
        self.peaks: dict[tuple[str, str], float] = {}

    def _measure(self, context):
        results = self._input.Eval(context)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            key = tuple(sorted((self._names.get(pair.id_A, "?"),
                                self._names.get(pair.id_B, "?"))))
            force = float(np.linalg.norm(info.contact_force()))
            if force > self.peaks.get(key, 0.0):
                self.peaks[key] = force

    def summary(self) -> list[dict]:
        return [{"between": list(k), "force": v} for k, v in sorted(self.peaks.items())]


def effort_summary(data: np.ndarray, time_step: float, names: list[str],
                   limits: np.ndarray) -> dict:
    """The per-joint measures from the per-step log `data` (3 n rows: asked,
    applied, velocity error; one column a plant step), each a {joint name: value}.

    peak_efforts, peak_asked_efforts: the largest applied and asked magnitude
    (N m; N on base_x and base_y); effort_limits; integrated_effort: the applied
    magnitude's integral over time (N m s, N s); time_at_limit (s): the steps
    the controller asked for more than the limit (the plant clips it);
    max_rate_error, rms_rate_error: the joint's velocity against its commanded
    velocity (rad/s, m/s)."""
    n = len(names)
    # One sample a step from t = 0 to the end: the last repeats the last step's.
    data = data[:, :-1] if data.shape[1] > 1 else data
    asked, applied, error = (np.abs(data[k * n:(k + 1) * n]) for k in range(3))
    empty = applied.shape[1] == 0

    def by_name(values):
        return {name: float(v) for name, v in zip(names, values, strict=True)}

    def peak(x):
        return np.zeros(n) if empty else x.max(axis=1)

    steps = max(applied.shape[1], 1)
    return {
        "peak_efforts": by_name(peak(applied)),
        "peak_asked_efforts": by_name(peak(asked)),
        "effort_limits": by_name(limits),
        "integrated_effort": by_name(applied.sum(axis=1) * time_step),
        "time_at_limit": by_name((asked > limits[:, None] + 1e-9).sum(axis=1) * time_step),
        "max_rate_error": by_name(peak(error)),
        "rms_rate_error": by_name(np.sqrt((error * error).sum(axis=1) / steps)),
    }
