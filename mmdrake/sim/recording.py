"""HTML recordings of a run: Drake's Meshcat, headless, as one offline file.

Meshcat runs with no browser attached, bound to localhost on a free port. The
diagram's MeshcatVisualizer publishes poses as the simulation goes; with
`StartRecording(..., set_visualizations_while_recording=False)` they only go into
the animation (nothing is sent over the socket), which costs the control loop
nothing measurable. After the run the paths of the end effector and the base are
added as lines, the recording is published, and `StaticHtml()` gives one
self-contained file (three.js, the scene and the animation inlined; no network).
"""

from __future__ import annotations

import contextlib
import logging

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.perception import PointCloud

DEFAULT_FPS = 30.0
GOAL_RGBA = Rgba(0.10, 0.70, 0.25, 0.85)
TIP_PATH_RGBA = Rgba(0.85, 0.15, 0.15, 1.0)
BASE_PATH_RGBA = Rgba(0.15, 0.30, 0.85, 1.0)
PLAN_PATH_RGBA = Rgba(0.55, 0.25, 0.85, 1.0)  # the route lamp's purple
SENSED_RGBA = Rgba(0.95, 0.20, 0.60, 1.0)  # the sensed map's points
SENSED_SNAPSHOT = 0.5  # s: the recording shows the sensed map at this interval
# The pilot's lamp above the goal, one colour per state (hidden while nominal).
PILOT_LAMPS = {"final": Rgba(0.10, 0.60, 0.95, 0.95),
               "route": Rgba(0.55, 0.25, 0.85, 0.95),
               "unwind": Rgba(0.15, 0.75, 0.70, 0.95),
               "escaping": Rgba(0.95, 0.80, 0.10, 0.95),
               "following": Rgba(0.95, 0.45, 0.05, 0.95),
               "gave_up": Rgba(0.85, 0.05, 0.05, 0.95)}
PILOT_STATE = {"final approach": "final", "route": "route", "route done": None,
               "route stalled": None,
               "unwind": "unwind", "unwound": None,
               "escapes on": "escaping", "follow boundary": "following",
               "escapes off": None, "gave up": "gave_up"}


@contextlib.contextmanager
def _quiet_drake():
    """Silences Drake's info log (Meshcat announces its URL) for the block."""
    logger = logging.getLogger("drake")
    previous = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(previous)


def make_meshcat() -> Meshcat:
    """A headless Meshcat on localhost only, on a free port, started quietly."""
    with _quiet_drake():
        return Meshcat(MeshcatParams(host="localhost", port=0))


def frame_room(meshcat: Meshcat, room_size, goal=None) -> None:
    """Points the camera at the room from its front (-y side), above: all in view."""
    sx, sy = (float(v) for v in room_size)
    span = max(sx, sy)
    target = np.array([sx / 2, 0.45 * sy, 0.2])
    camera = np.array([sx / 2, -0.18 * span, 0.78 * span])
    meshcat.SetCameraPose(camera, target)


class Recorder:
    """Records one run of a diagram built with `build_diagram(..., meshcat=...)`.

    Call `start()` before simulating and `finish(result)` after; `finish` returns
    the HTML text. The goal marker is added at `start()`, the paths at `finish()`.
    """

    def __init__(self, built, fps: float = DEFAULT_FPS):
        if built.meshcat is None:
            raise ValueError("the diagram was built without a Meshcat")
        if not fps > 0:
            raise ValueError(f"frames per second must be positive, got {fps}")
        self.built = built
        self.meshcat = built.meshcat
        self.fps = float(fps)

    def start(self) -> None:
        m = self.meshcat
        s = self.built.scenario
        m.SetProperty("/Grid", "visible", False)
        m.SetProperty("/Axes", "visible", False)
        m.SetObject("/marks/goal", Sphere(0.05), GOAL_RGBA)
        m.SetTransform("/marks/goal", RigidTransform(np.asarray(s.goal, dtype=float)))
        # A thin post from the floor to the goal shows its height in any view.
        gx, gy, gz = (float(v) for v in s.goal)
        m.SetLine("/marks/goal_post", np.array([[gx, gx], [gy, gy], [0.0, gz]]),
                  2.0, GOAL_RGBA)
        frame_room(m, s.room.size)
        m.StartRecording(frames_per_second=self.fps,
                         set_visualizations_while_recording=False)

    def finish(self, result) -> str:
        """Stops recording, draws the paths, publishes; returns the HTML."""
        m = self.meshcat
        add_pilot_events(m, self.built, result.report.get("pilot_events", []))
        add_sensed_points(m, self.built)
        m.StopRecording()
        add_paths(m, self.built, result.trajectory)
        m.PublishRecording()
        return m.StaticHtml()


def add_paths(meshcat: Meshcat, built, trajectory: dict) -> None:
    """The end effector's path and the base's path (on the floor) as lines, and the
    pilot's timed motion of the base when it planned one."""
    q = trajectory["q"]
    tip = trajectory["tip"]
    if len(q) < 2:
        return
    robot = built.robot
    xy = q[:, [robot.q_index["base_x"], robot.q_index["base_y"]]]
    base = np.column_stack([xy, np.full(len(xy), 0.01)])
    meshcat.SetLine("/paths/end_effector", np.ascontiguousarray(tip.T), 2.0, TIP_PATH_RGBA)
    meshcat.SetLine("/paths/base", np.ascontiguousarray(base.T), 2.0, BASE_PATH_RGBA)
    motion = None if built.pilot is None else built.pilot.planned_motion
    if motion is not None and len(motion.states) > 1:
        plan = np.column_stack([motion.states[:, :2], np.full(len(motion.states), 0.005)])
        meshcat.SetLine("/paths/planned_base", np.ascontiguousarray(plan.T), 2.0,
                        PLAN_PATH_RGBA)


def add_sensed_points(meshcat: Meshcat, built) -> None:
    """In sensed mode, the obstacle map's points under `/sensed` (toggleable in
    Meshcat's tree): one point cloud per SENSED_SNAPSHOT seconds, each visible
    from its time to the next. Call while the recording is still on."""
    obstacle_map = built.systems.get("obstacle_map")
    if obstacle_map is None or not obstacle_map.history:
        return
    shown = []
    for t, m in obstacle_map.history:
        if not shown or t >= shown[-1][0] + SENSED_SNAPSHOT:
            shown.append((t, m))
    shown[-1] = (shown[-1][0], obstacle_map.latest)
    for k, (t, m) in enumerate(shown):
        path = f"/sensed/points_{k:03d}"
        cloud = PointCloud(len(m))
        if len(m):
            cloud.mutable_xyzs()[:] = m.points.T
        meshcat.SetObject(path, cloud, point_size=0.04, rgba=SENSED_RGBA)
        meshcat.SetProperty(path, "visible", k == 0, 0.0)
        if k:
            meshcat.SetProperty(f"/sensed/points_{k - 1:03d}", "visible", False, t)
            meshcat.SetProperty(path, "visible", True, t)


def add_pilot_events(meshcat: Meshcat, built, events) -> None:
    """The pilot's decisions as a lamp above the goal that changes with them in
    the animation: yellow while escaping (noise, avoid-past), orange while following
    an obstacle's boundary, red once it gave up, hidden while nominal. Call while
    the recording is still on, so the changes land at their times."""
    gx, gy, gz = (float(v) for v in built.scenario.goal)
    for name, rgba in PILOT_LAMPS.items():
        path = f"/pilot/{name}"
        meshcat.SetObject(path, Sphere(0.08), rgba)
        meshcat.SetTransform(path, RigidTransform([gx, gy, gz + 0.4]))
        meshcat.SetProperty(path, "visible", False, 0.0)
    for event in events:
        if event["action"] not in PILOT_STATE:
            continue
        state = PILOT_STATE[event["action"]]
        for name in PILOT_LAMPS:
            meshcat.SetProperty(f"/pilot/{name}", "visible", name == state,
                                float(event["time"]))
