"""The HTML recording: self-contained, and played by a real browser with no network.

Headless Chromium (Debian's package, installed by `scripts/setup-system.sh test`) is
driven over the DevTools protocol on a pipe (`--remote-debugging-pipe`: no port, no
websocket library). The page is loaded from disk with the network emulated offline
and every non-local host unresolvable; the test checks that no script error occurs,
that only file: and data: URLs are requested, that the canvas shows the scene, and
that the animation lasts the run's length and plays. Screenshots go to the test's
temporary folder (or to $MMDRAKE_SCREENSHOTS when set).
"""

from __future__ import annotations

import base64
import fcntl
import io
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from mmdrake.outputs.files import write_text
from mmdrake.sim.loading import load_scenario
from mmdrake.sim.recording import DEFAULT_FPS, Recorder, make_meshcat
from mmdrake.sim.session import run_scenario

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
    "--remote-debugging-pipe", "--window-size=1024,768", "--hide-scrollbars",
    # No network: a dead proxy and no name resolution, on top of offline emulation.
    "--proxy-server=127.0.0.1:9", "--host-resolver-rules=MAP * ~NOTFOUND",
]


class Browser:
    """Headless Chromium driven by the DevTools protocol over fds 3 and 4."""

    def __init__(self, executable: str):
        self._profile = tempfile.TemporaryDirectory(prefix="mmdrake-chromium-")
        to_child, self._w = os.pipe()
        self._r, from_child = os.pipe()
        # Move the child's ends above 10 so that dup2 onto 3 and 4 cannot clobber them.
        a = fcntl.fcntl(to_child, fcntl.F_DUPFD_CLOEXEC, 10)
        b = fcntl.fcntl(from_child, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(to_child)
        os.close(from_child)

        def child_fds():
            os.dup2(a, 3)
            os.dup2(b, 4)

        self.proc = subprocess.Popen(
            [executable, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile.name}",
             "about:blank"], preexec_fn=child_fds, stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            # close_fds would close 3 and 4 after preexec_fn; Python's own fds are
            # not inheritable anyway.
            close_fds=False)
        os.close(a)
        os.close(b)
        self._buf = b""
        self._id = 0
        self.events: list[dict] = []
        self.session = None

    def send(self, method: str, params: dict | None = None, timeout: float = 60.0):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if self.session:
            msg["sessionId"] = self.session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self._read(deadline)
            if m.get("id") == self._id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m["result"]
            self.events.append(m)

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._r], [], [], left)
            if ready:
                chunk = os.read(self._r, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed the DevTools pipe")
                self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def pump(self, seconds: float) -> None:
        """Collects events for `seconds`."""
        deadline = time.monotonic() + seconds
        try:
            while True:
                self.events.append(self._read(deadline))
        except TimeoutError:
            pass

    def wait_event(self, method: str, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == method for e in self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {method} in {timeout} s")
            self.pump(0.05)

    def open_page(self) -> None:
        """A new tab, attached (flat session), offline."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.send("Target.attachToTarget",
                                 {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Network", "Log"):
            self.send(f"{domain}.enable")
        self.send("Network.emulateNetworkConditions", {
            "offline": True, "latency": 0, "downloadThroughput": -1,
            "uploadThroughput": -1})

    def evaluate(self, expression: str):
        r = self.send("Runtime.evaluate", {"expression": expression,
                                           "returnByValue": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self) -> bytes:
        return base64.b64decode(self.send("Page.captureScreenshot",
                                          {"format": "png"})["data"])

    def close(self) -> None:
        try:
            self.session = None
            self.send("Browser.close", timeout=5)
        except (RuntimeError, TimeoutError, OSError):
            pass
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._w)
        os.close(self._r)
        self._profile.cleanup()


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.fail("chromium is not installed: run `bash scripts/setup-system.sh test` "
                    "(as root) or `make test`")
    return exe


def load_recording(browser: Browser, path: Path) -> None:
    """Opens the HTML file and waits until its animation is loaded."""
    browser.open_page()
    browser.send("Page.navigate", {"url": path.resolve().as_uri()})
    browser.wait_event("Page.loadEventFired")
    deadline = time.monotonic() + 30
    while not browser.evaluate("typeof viewer !== 'undefined' && "
                               "viewer.animator.duration > 0"):
        assert time.monotonic() < deadline, "the animation never loaded"
        browser.pump(0.1)


def png_pixels(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


def _colours(px: np.ndarray) -> int:
    """How many distinct RGB colours an image has."""
    return len(np.unique((px[..., 0] << 16) | (px[..., 1] << 8) | px[..., 2]))


def orange_pixels(img: np.ndarray) -> int:
    """Pixels of the arm's orange (0.93, 0.52, 0.13), lit or shaded."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 150) & (g > 60) & (g < 170) & (b < 90) & (r - b > 100)))


def record(scenario, path: Path):
    """The session's recorded run of `scenario`, its HTML written to `path`:
    (RunResult, html)."""
    result = run_scenario(scenario, record=True)
    write_text(path, result.html)
    return result, result.html


@pytest.fixture(scope="session")
def recording(tmp_path_factory):
    """A short recorded run with an obstacle: (html path, run result)."""
    s = load_scenario(ROOT / "scenarios" / "fig5_one_obstacle.yaml")
    s.duration = 4.0
    path = tmp_path_factory.mktemp("recording") / "recording.html"
    result, _ = record(s, path)
    return path, result


def test_html_is_one_self_contained_file(recording):
    path, result = recording
    text = path.read_text()
    assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:2000]
    assert "<script src=" not in text and "<link " not in text   # nothing fetched
    assert 'fetch("data:' in text           # the scene is inlined as data: URLs
    assert 1.0e6 < len(text) < 10e6
    assert result.report["simulated_time"] == pytest.approx(4.0, abs=0.02)


def test_recorder_needs_meshcat_and_positive_fps():
    from mmdrake.sim.builder import build_diagram

    s = load_scenario(ROOT / "scenarios" / "fig4_no_obstacles.yaml")
    with pytest.raises(ValueError, match="without a Meshcat"):
        Recorder(build_diagram(s))
    with pytest.raises(ValueError, match="positive"):
        Recorder(build_diagram(s, meshcat=make_meshcat()), fps=0)


def test_meshcat_is_local_only():
    m = make_meshcat()
    url = m.web_url()
    assert url.startswith("http://localhost:") or url.startswith("http://127.0.0.1:")


def test_html_plays_offline_in_chromium(recording, tmp_path):
    path, result = recording
    shots = Path(os.environ.get("MMDRAKE_SCREENSHOTS", tmp_path))
    shots.mkdir(parents=True, exist_ok=True)
    browser = Browser(chromium())
    try:
        start = time.monotonic()
        load_recording(browser, path)
        load_time = time.monotonic() - start
        duration = browser.evaluate("viewer.animator.duration")
        t1 = browser.evaluate("viewer.animator.time")
        browser.pump(1.0)
        t2 = browser.evaluate("viewer.animator.time")
        playing = browser.evaluate("viewer.animator.playing")
        canvas = browser.evaluate("(() => { const c = document.querySelector('canvas');"
                                  " return c ? [c.width, c.height] : null; })()")
        browser.evaluate("viewer.animator.pause()")
        images = {}
        for name, t in (("start", 0.0), ("end", duration)):
            browser.evaluate(f"viewer.animator.seek({t})")
            browser.pump(0.6)
            data = browser.screenshot()
            (shots / f"recording_{name}.png").write_bytes(data)
            images[name] = png_pixels(data)
        browser.pump(0.2)
    finally:
        browser.close()

    events = browser.events
    errors = [e for e in events if e.get("method") == "Runtime.exceptionThrown"]
    errors += [e for e in events if e.get("method") == "Runtime.consoleAPICalled"
               and e["params"].get("type") == "error"]
    errors += [e for e in events if e.get("method") == "Log.entryAdded"
               and e["params"]["entry"].get("level") == "error"]
    assert not errors, f"script errors: {errors[:3]}"
    urls = [e["params"]["request"]["url"] for e in events
            if e.get("method") == "Network.requestWillBeSent"]
    assert urls and all(u.startswith(("file:", "data:")) for u in urls), \
        [u[:60] for u in urls if not u.startswith(("file:", "data:"))]
    failed = [e for e in events if e.get("method") == "Network.loadingFailed"]
    assert not failed, failed[:3]

    # The animation lasts the run (to a frame) and plays.
    sim = result.report["simulated_time"]
    assert duration == pytest.approx(sim, abs=1.5 / DEFAULT_FPS + 0.02)
    assert playing and t2 > t1
    assert canvas and canvas[0] > 0 and canvas[1] > 0
    assert load_time < 30

    # The canvas is not blank: many colours, the arm's orange, and it moves.
    for img in images.values():
        assert img.shape[0] >= 600 and img.shape[1] >= 1000
        assert img.std() > 10
        assert _colours(img) > 500
        assert orange_pixels(img) > 30
    changed = np.any(np.abs(images["start"] - images["end"]) > 30, axis=2)
    assert changed.mean() > 0.001, "the robot does not move between start and end"


def test_pilot_events_show_in_the_recording(tmp_path):
    """The pilot's decisions (issue 7) light a lamp above the goal at their times."""
    from mmdrake.sim.loading import scenario_from_data
    from tests.test_escapes import START, TRAPS

    data = {"start": START, "duration": 40.0, **TRAPS["pocket"],
            "pilot": {"plan_first": False}}  # a route after a stall
    path = tmp_path / "pocket.html"
    result, _ = record(scenario_from_data(data, "pocket"), path)
    events = {e["action"]: e["time"] for e in result.report["pilot_events"]}
    assert {"route", "route done"} <= set(events)
    browser = Browser(chromium())
    try:
        load_recording(browser, path)
        browser.evaluate("viewer.animator.pause()")
        lamps = "['final', 'route', 'unwind', 'escaping', 'following', 'gave_up']" \
                ".map(n => viewer.scene_tree.find(['pilot', n]).object.visible)"
        seen = {}
        for name, t in (("before", events["route"] - 1.0),
                        ("route", events["route"] + 0.5),
                        ("after", events["route done"] + 0.3)):
            browser.evaluate(f"viewer.animator.seek({t})")
            browser.pump(0.3)
            seen[name] = browser.evaluate(lamps)
    finally:
        browser.close()
    off = [False] * 6
    assert seen == {"before": off, "route": [False, True] + [False] * 4, "after": off}


def test_the_timed_motion_is_drawn_in_the_recording():
    """scenarios/pilot_timed.yaml: the pilot's planned motion of the base is a line
    on the floor of the recording, beside the base's own path, through the planned
    states; a reactive run (`plan_first: false`) has none."""
    from mmdrake.sim.builder import build_diagram
    from mmdrake.sim.recording import add_paths
    from mmdrake.sim.session import simulate

    class Lines:
        def __init__(self):
            self.lines = {}

        def SetLine(self, path, vertices, *args):  # noqa: N802 (Meshcat's name)
            self.lines[path] = np.asarray(vertices)

    root = Path(__file__).resolve().parents[1]
    drawn = {}
    for name in ("pilot_timed", "pilot_pocket"):
        built = build_diagram(load_scenario(root / "scenarios" / f"{name}.yaml"))
        result = simulate(built)
        drawn[name] = Lines()
        add_paths(drawn[name], built, result.trajectory)
    assert set(drawn["pilot_pocket"].lines) == {"/paths/end_effector", "/paths/base"}
    plan = drawn["pilot_timed"].lines["/paths/planned_base"]
    fresh = build_diagram(load_scenario(root / "scenarios" / "pilot_timed.yaml"))
    assert np.array_equal(plan[:2].T, fresh.pilot.planned_motion.states[:, :2])
    assert np.all(plan[2] < 0.01)  # on the floor
