"""What a user sets of the pilot (paper section 6): four fields; the rest of its
rules are the named constants of `stages`, `motion_plan` and `navigator`."""

import dataclasses


@dataclasses.dataclass
class PilotConfig:
    """The pilot (paper section 6): plans the base's motion, watches progress,
    reconfigures the schemas when it stops, and ends a hopeless run."""

    enabled: bool = True  # the pilot in the diagram (`method: paper` leaves it out)
    plan_first: bool = True  # plan a timed motion of the base before the start and drive it
    patience: float = 1.5  # s; without progress this long, the pilot acts
    give_up_after: float = 15.0  # s; with the escapes on this long in all, the run ends
