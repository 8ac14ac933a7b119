"""The limits on a scenario, in one place: every entry point is checked against them.

Each is a named constant with its unit. They keep a run bounded in time and memory
whatever the input: a file, a command-line override, a bench variant or data built
in Python. `mmdrake.sim.loading` checks the document's size and structure before any
value is built from it; `mmdrake.sim.validate` checks the values.
"""

MAX_FILE_BYTES = 4_000_000  # bytes; a scenario file (or an inline --variant)
MAX_NODES = 200_000  # values in a document (mappings, lists, scalars), aliases expanded
MAX_DEPTH = 32  # levels of nesting in a document
MAX_STRING = 10_000  # characters in one string (the description included)
MAX_NUMBER = 1.0e6  # the magnitude of any number (m, s, gains, ...)
MAX_SEED = 2**32 - 1  # the largest seed
# Fields whose own, tighter limit (checked by `mmdrake.sim.validate`) is reported
# instead of MAX_NUMBER's for a finite number past it.
OWN_LIMIT_FIELDS = ("duration", "control_period")

MAX_ROOM_SIDE = 200.0  # m; a side of the room
# The pilot's navigator keeps a grid of 0.05 m cells over the room (its memory grows
# with the room's area; its work is spread over the pilot's checks), and its timed
# motion searches a window round the start and the goal.
MAX_PILOT_ROOM_SIDE = 80.0  # m; a side of the room when the pilot is on
# SceneGraph's collision filter holds a table of every pair of proximity geometries:
# registering them costs time and memory that grow with the square of their number.
MAX_OBSTACLES = 1000  # obstacles in a scenario

# Every obstacle within it costs its pairs' signed distances at each step.
MAX_INFLUENCE = 2.0  # m; controller.avoid_obstacles.influence

# A moving obstacle's pose is a function of time, its path searched at every step.
MAX_PATH_POINTS = 1000  # points in a moving obstacle's path
MAX_OBSTACLE_SPEED = 3.0  # m/s; a moving obstacle's speed (a person's brisk walk is 1.5)
MAX_MOVING_OBSTACLES = 50  # moving obstacles in a scenario

MIN_CONTROL_PERIOD = 1.0e-4  # s
MAX_CONTROL_PERIOD = 0.1  # s
MAX_DURATION = 1000.0  # s; simulated time
MAX_STEPS = 200_000  # control steps in a run: duration / control_period
MIN_GOAL_TOLERANCE = 1.0e-4  # m (0.1 mm)
# Dynamic mode (`dynamics`): the plant's log keeps 24 numbers a plant step.
MIN_TIME_STEP = 1.0e-4  # s; dynamics.time_step
MAX_PLANT_STEPS = 300_000  # plant steps in a dynamic run: duration / dynamics.time_step
MAX_PAYLOAD = 2.0  # kg; dynamics.payload, twice the A251's nominal payload
MAX_NAME = 100  # characters in a scenario's name (its output folder)
MAX_POSES = 100  # robot poses drawn in a room view (`mmdrake run --poses`)


def clip(text: str, width: int = 80) -> str:
    """`text` on one line, cut to `width` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[:width - 3] + "..."


def shorten(value, width: int = 60) -> str:
    """`repr(value)` cut to about `width` characters, for one-line messages."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring, r.maxother, r.maxlist, r.maxdict, r.maxlevel = width, width, 6, 4, 3
    r.maxlong = 40
    text = r.repr(value)
    return text if len(text) <= width + 10 else text[:width] + "..."
