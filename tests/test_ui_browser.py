"""End to end in headless Debian Chromium: `heeler sim` + `heeler workstation --ui`, and `heeler ui` for two robots.

The test watches the wire itself (its own Zenoh client) to check what a click and a button
really published, and what the robot process really reports.
"""

from __future__ import annotations

import re
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.transport import Wire
from tests.conftest import REPO, endpoint_overrides
from tests.ui_util import (SharedChromium, StandInRobot, chromium_or_skip, config, free_port, keep_publishing, message,
                           numbered_jpeg, shared_chromium, ui_service, wait_page, wait_page_value, wait_until)
from workstation_side.detection.messages import detections_message
from workstation_side.detection.types import Detections

pytestmark = pytest.mark.slow
PAGE_UP_S = 120.0  # wall seconds for `heeler workstation --ui` to serve its page: only a broken start takes this long


def http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1.0) as r:
            return r.status == 200
    except OSError:
        return False


def stop(proc: subprocess.Popen) -> str:
    proc.terminate()
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err or ""


class Watcher:
    """The test's own Zenoh client on one robot: what was selected, and the robot's own safety status."""

    def __init__(self, cfg: Any, ns: str = "robot1") -> None:
        self.wire = Wire.open(cfg, "test", namespace=ns)
        self.selects: list[Any] = []
        self.safety: list[dict[str, str]] = []
        self.frames: set[int] = set()
        self.wire.subscribe(keys.SELECT, lambda msg, info: self.selects.append(msg), latest_only=False)
        self.wire.subscribe(keys.STATUS, self._on_status, latest_only=False)

    def watch_frames(self) -> None:
        self.wire.subscribe(keys.COLOR, lambda msg, info: self.frames.add(info.frame), latest_only=False)

    def _on_status(self, msg: Any, info: Any) -> None:
        for s in msg.status:
            if s.name == "robot/safety":
                self.safety.append(m.status_values(s))

    def estop(self) -> str | None:
        return self.safety[-1]["estop"] if self.safety else None

    def close(self) -> None:
        self.wire.close()


class Logged:
    """``heeler ARGS`` as its own process, its output to a file (a pipe nobody reads would fill and block it)."""

    def __init__(self, folder: Path, name: str, *args: str) -> None:
        self.log = folder / f"{name}.log"
        with self.log.open("w") as out:
            self.proc = subprocess.Popen([sys.executable, "-m", "common.cli", *args], cwd=REPO, stdout=out,
                                         stderr=subprocess.STDOUT, text=True)

    def tail(self, n: int = 3000) -> str:
        return self.log.read_text()[-n:]

    def stop(self) -> None:
        stop(self.proc)


@pytest.fixture(scope="module")
def chromium() -> Iterator[SharedChromium]:
    """One browser for the module (a context of its own per page)."""
    with shared_chromium() as browser:
        yield browser


@pytest.fixture(scope="module")
def sim_ui(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str, Logged]]:
    """`heeler sim --scenario corridor_blue` and `heeler workstation --ui 127.0.0.1:PORT`, as a user starts them.

    The target waits where the robot sees it (it sets off after 10 minutes, not 3 s): on a loaded machine the
    page may come up only once a walking target has left the lab, and the tests need people in view."""
    chromium_or_skip()
    logs = tmp_path_factory.mktemp("sim_ui")
    port, ui_port = free_port(), free_port()
    scenario = (REPO / "configs" / "scenarios" / "corridor_blue.toml").read_text()
    assert scenario.count("start_s = 3.0") == 1
    (logs / "corridor_blue_waiting.toml").write_text(scenario.replace("start_s = 3.0", "start_s = 600.0"))
    sim = Logged(logs, "sim", "sim", "--scenario", str(logs / "corridor_blue_waiting.toml"), *endpoint_overrides(port))
    # Perception (when the workstation has it) sees the simulator through the oracle detector.
    ws = Logged(logs, "workstation", "workstation", "--ui", f"127.0.0.1:{ui_port}", "--set", 'detector.kind="oracle"',
                *endpoint_overrides(port))
    url = f"http://127.0.0.1:{ui_port}/"
    try:
        # Until the page answers or the workstation has exited; the cap only ends a hung start. A loaded machine
        # (another test file's processes run beside these) can take half a minute to start both processes.
        wait_until(lambda: http_ok(url + "api/robots") or ws.proc.poll() is not None, PAGE_UP_S, 0.2)
        if not http_ok(url + "api/robots"):
            pytest.fail("the workstation's page never came up:\n" + ws.tail())
        yield config(port), url, ws
    finally:
        ws.stop()
        sim.stop()


def shown_color(page: Any) -> int:
    return page.evaluate("heeler.shown.color")


def test_clicking_a_person_makes_the_identifier_track_them(chromium: SharedChromium,
                                                           sim_ui: tuple[Any, str, Logged], tmp_path: Path) -> None:
    """The acceptance: a click on a person in the page → the identifier's state TRACKING with that person.

    First in the module, while the scenario's people are still in front of the robot."""
    cfg, url, workstation = sim_ui
    watcher = Watcher(cfg)
    targets: list[Any] = []
    watcher.wire.subscribe(keys.TARGET, lambda msg, info: targets.append(msg), latest_only=False)
    try:
        assert wait_until(lambda: targets, 10), "the workstation publishes no TargetState\n" + workstation.tail()
        with chromium.page(width=1280, height=1000) as page:
            page.goto(url)
            page.click("#clear")  # nobody is the target: the click alone must make one
            assert wait_until(lambda: targets[-1].state == 0, 10), f"state {targets[-1].state} after Clear"
            # The biggest person in view (the simulator's target walks ahead in this scenario).
            pick = """(() => { const t = heeler.state.target; if (!t || !heeler.shown.color) return null;
                const c = t.people.filter(p => p.box && p.track_id >= 0);
                const area = (p) => (p.box[2] - p.box[0]) * (p.box[3] - p.box[1]);
                c.sort((a, b) => area(b) - area(a));
                return c.length ? c[0] : null; })()"""
            person = wait_page_value(page, pick, 30)
            assert person, "nobody with a box in view"
            u0, v0, u1, v1 = person["box"]
            rect = page.evaluate("(() => { const r = document.getElementById('color').getBoundingClientRect(); "
                                 "return {x: r.left, y: r.top, w: r.width, h: r.height}; })()")
            k = rect["w"] / 640
            page.mouse.click(rect["x"] + (u0 + u1) / 2 * k, rect["y"] + (v0 + 0.4 * (v1 - v0)) * k)
            assert wait_until(lambda: watcher.selects, 5)
            tid = person["track_id"]
            assert wait_until(lambda: targets[-1].state == 2 and targets[-1].track_id == tid, 15), \
                f"state {targets[-1].state}, track {targets[-1].track_id}; clicked #{tid}\n{workstation.tail()}"
            assert wait_page(page, "heeler.state.target.state === 'TRACKING' && "
                                   f"heeler.state.target.track_id === {tid}")
            assert page.inner_text("#target-track") == f"#{tid}"
            time.sleep(0.5)
            page.screenshot(path=str(tmp_path / "tracking.png"), full_page=True)
    finally:
        watcher.close()


def test_page_shows_the_sims_frames_depth_and_scan(chromium: SharedChromium,
                                                   sim_ui: tuple[Any, str, Logged], tmp_path: Path) -> None:
    cfg, url, _ = sim_ui
    watcher = Watcher(cfg)
    watcher.watch_frames()
    requests: list[str] = []
    try:
        with chromium.page(width=1280, height=1000) as page:
            page.on("request", lambda r: requests.append(r.url))
            page.goto(url)
            assert wait_page(page, "heeler.shown.color >= 5 && heeler.shown.depth >= 2 && heeler.state.scan", 30)
            size = page.evaluate("heeler.imageSize")
            assert size == {"width": 640, "height": 480}
            # The frame on screen is one the robot published (its counter), and it is a picture, not a blank.
            shown = page.evaluate("heeler.lastFrame.color.frame")
            assert shown in watcher.frames
            spread = page.evaluate("""(() => { const c = document.getElementById('color');
                const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                let lo = 255, hi = 0;
                for (let i = 0; i < d.length; i += 4 * 97) { lo = Math.min(lo, d[i]); hi = Math.max(hi, d[i]); }
                return hi - lo; })()""")
            assert spread > 50
            assert page.evaluate("heeler.state.alive.robot && heeler.state.alive.workstation")
            assert page.evaluate("Object.keys(heeler.state.status).includes('robot/safety')")
            assert page.evaluate("heeler.state.scan.ranges.filter(r => r !== null).length") > 100
            before = shown_color(page)
            time.sleep(1.0)
            assert shown_color(page) > before  # live: frames keep coming
            page.screenshot(path=str(tmp_path / "ui.png"), full_page=True)
            assert page.errors == []  # type: ignore[attr-defined]
        assert (tmp_path / "ui.png").stat().st_size > 10_000
        assert requests and all(r.startswith(url) or r.startswith("data:") for r in requests)  # nothing from outside
    finally:
        watcher.close()


def test_click_publishes_the_pixel_in_camera_coordinates(chromium: SharedChromium,
                                                         sim_ui: tuple[Any, str, Logged]) -> None:
    cfg, url, _ = sim_ui
    watcher = Watcher(cfg)
    try:
        with chromium.page(width=1700, height=1000) as page:  # room for the enlarged view in its column
            page.goto(url)
            assert wait_page(page, "heeler.shown.color >= 1", 30)
            # Show the 640 × 480 image at 960 × 720: 1.5 screen pixels per camera pixel.
            page.add_style_tag(content="#color { width: 960px !important; height: 720px !important; }")
            rect = page.evaluate("(() => { const r = document.getElementById('color').getBoundingClientRect(); "
                                 "return {x: r.left, y: r.top, w: r.width, h: r.height}; })()")
            assert (rect["w"], rect["h"]) == (960, 720)
            page.mouse.click(rect["x"] + 300, rect["y"] + 150)
            assert wait_until(lambda: watcher.selects, 5)
            sel = watcher.selects[-1]
            assert (sel.mode, sel.u, sel.v) == (0, 200, 100)
            page.mouse.click(rect["x"] + 959, rect["y"] + 719)  # the bottom-right pixel
            assert wait_until(lambda: len(watcher.selects) == 2, 5)
            assert (watcher.selects[1].u, watcher.selects[1].v) == (639, 479)
            page.click("#clear")
            assert wait_until(lambda: len(watcher.selects) == 3, 5) and watcher.selects[2].mode == 3
            page.click("#nearest")
            assert wait_until(lambda: len(watcher.selects) == 4, 5) and watcher.selects[3].mode == 2
            assert wait_page(page, "heeler.commands.length === 4 && heeler.commands.every(c => c.ok === true)", 5)
    finally:
        watcher.close()


def test_estop_button_makes_the_robot_report_the_estop(chromium: SharedChromium,
                                                       sim_ui: tuple[Any, str, Logged], tmp_path: Path) -> None:
    """The e-stop round trip against the simulated robot, by the Esc shortcut and by the button: the page says
    ENGAGED only once the robot's own safety status does, with how long that took."""
    cfg, url, _ = sim_ui
    watcher = Watcher(cfg)
    try:
        with chromium.page() as page:
            page.goto(url)
            assert wait_page(page, "heeler.state.status && heeler.state.status['robot/safety']", 30)
            assert wait_until(lambda: watcher.estop() == "released", 5)
            assert page.is_hidden("#estop-banner")
            assert wait_page(page, "document.getElementById('estop-confirm').textContent === "
                                   "\"robot's e-stop: released\"", 5)
            for engage in (lambda: page.keyboard.press("Escape"), lambda: page.click("#estop")):
                engage()
                # The robot process's own status says so (its safety layer latched it), and so does the page.
                assert wait_until(lambda: watcher.estop() == "engaged", 5)
                assert watcher.safety[-1]["estop_source"] == "topic"
                assert wait_page(page, "heeler.estop.confirmMs !== null", 5)
                confirm = page.inner_text("#estop-confirm")
                assert re.fullmatch(r"ENGAGED: the robot confirmed in \d+ ms", confirm), confirm
                assert 0 <= page.evaluate("heeler.estop.confirmMs") < 5000
                assert wait_page(page, "document.getElementById('safety-estop').textContent === 'e-stop engaged'", 5)
                assert page.is_visible("#estop-banner")
                assert "E-STOP ENGAGED by topic" in page.inner_text("#estop-banner")
                assert "stopped: e-stop" in page.inner_text("#limits-text")
                page.screenshot(path=str(tmp_path / "estop.png"))
                page.click("#release")
                assert wait_until(lambda: watcher.estop() == "released", 5)
                assert wait_page(page, "document.getElementById('safety-estop').textContent === 'e-stop released'", 5)
                assert page.is_hidden("#estop-banner")
    finally:
        watcher.close()


def status_array(*statuses: tuple[str, int, str, dict[str, Any]]) -> Any:
    return m.diagnostic_array(m.now_ns(), [m.diagnostic_status(*s) for s in statuses])


def test_the_robots_limits_are_shown_beside_the_control_state_at_the_top(chromium: SharedChromium,
                                                                         tmp_path: Path) -> None:
    """A robot held by its LiDAR stop zone while control says it follows: the page's top says both, side by side."""
    chromium_or_skip()
    port = free_port()
    cfg = config(port)
    robot = StandInRobot(cfg)
    held = "lidar stop zone: obstacle 0.47 m ahead (turning in place allowed)"
    try:
        with ui_service(cfg) as ui, chromium.page(width=1280, height=900) as page:
            page.goto(ui.url)

            def publish(*statuses: tuple) -> None:
                robot.wires["robot1"].publish(keys.STATUS, status_array(*statuses))

            def until(expr: str, *statuses: tuple) -> None:
                deadline = time.monotonic() + 15
                while not page.evaluate(expr) and time.monotonic() < deadline:
                    publish(*statuses)
                    time.sleep(0.2)
                assert page.evaluate(expr), page.inner_text("#statebar")

            control = ("control", 0, "following: 0.97 m/s, 0.00 rad/s", {"state": "following", "vx": 0.97})
            until("document.getElementById('limits-text').textContent.includes('lidar stop zone')", control,
                  ("robot/safety", 1, held, {"stop_reason": "", "limits": held, "estop": "released"}))
            assert page.inner_text("#control-text") == "following: 0.97 m/s, 0.00 rad/s"
            assert page.inner_text("#limits-text") == f"limited: {held}"
            assert "lvl1" in page.get_attribute("#safety-limits", "class")
            control_box, limits_box = (page.locator(s).bounding_box() for s in ("#control-state", "#safety-limits"))
            assert limits_box["y"] < 120 and abs(limits_box["y"] - control_box["y"]) < 5  # at the top, side by side
            assert limits_box["x"] > control_box["x"]
            page.screenshot(path=str(tmp_path / "limits.png"))
            until("document.getElementById('limits-text').textContent.startsWith('stopped')", control,
                  ("robot/safety", 2, "e-stop", {"stop_reason": "e-stop", "limits": "", "estop": "engaged"}))
            assert page.inner_text("#limits-text") == "stopped: e-stop"
            assert "lvl2" in page.get_attribute("#safety-limits", "class")
            until("document.getElementById('limits-text').textContent.startsWith('clear')", control,
                  ("robot/safety", 0, "clear", {"stop_reason": "", "limits": "", "estop": "released"}))
            assert page.errors == []  # type: ignore[attr-defined]
    finally:
        robot.close()


def test_panes_wait_for_frames_and_an_unconfirmed_estop_says_so(chromium: SharedChromium, tmp_path: Path) -> None:
    """Before a robot's first frame each pane says it is waiting for it; an e-stop the robot does not confirm is
    reported as not confirmed, and one it confirms (its safety status says engaged) as confirmed."""
    chromium_or_skip()
    port = free_port()
    cfg = config(port, "ui.stale_s=1.0")
    robot = StandInRobot(cfg)
    estops = robot.listen(keys.ESTOP)
    try:
        with ui_service(cfg) as ui, chromium.page() as page:
            page.goto(ui.url)
            assert wait_page(page, "heeler.robot === 'robot1'", 10)
            for pane in ("#color-waiting", "#depth-waiting"):
                assert page.is_visible(pane) and page.inner_text(pane) == "Waiting for frames from robot1"
            keep_publishing(robot, lambda: page.evaluate("heeler.shown.color >= 2"))
            assert wait_page(page, "document.getElementById('color-waiting').hidden", 2)
            assert page.is_visible("#depth-waiting")  # no depth came
            assert wait_page(page, "document.getElementById('color-waiting').textContent"
                                   ".startsWith('No frames from robot1 for')", 5)  # and then none came
            # Nobody answers: not confirmed (the POST went through, but that is not the robot).
            page.keyboard.press("Escape")
            assert wait_until(lambda: estops and estops[-1].data is True, 5)
            assert wait_page(page, "document.getElementById('estop-confirm').textContent"
                                   ".startsWith('NOT confirmed by the robot')", 5)
            assert "error" in page.get_attribute("#estop-confirm", "class")
            # The robot confirms: its safety status says engaged.
            deadline = time.monotonic() + 10
            while page.evaluate("heeler.estop.confirmMs === null") and time.monotonic() < deadline:
                robot.wires["robot1"].publish(keys.STATUS, status_array(
                    ("robot/safety", 2, "e-stop", {"stop_reason": "e-stop", "estop": "engaged", "estop_source": "topic"})))
                time.sleep(0.1)
            assert page.evaluate("heeler.estop.confirmMs") is not None
            assert page.inner_text("#estop-confirm").startswith("ENGAGED: the robot confirmed in")
            assert page.errors == []  # type: ignore[attr-defined]
    finally:
        robot.close()


def test_heeler_ui_serves_two_robots_and_the_selector_switches(chromium: SharedChromium, tmp_path: Path) -> None:
    """`heeler ui` on its own (a third computer's view): the selector picks the robot whose frames are
    shown and to whom a click goes."""
    chromium_or_skip()
    port = free_port()
    cfg = config(port, 'robot.namespaces=["robot1", "robot2"]')
    robot = StandInRobot(cfg, ("robot1", "robot2"))
    selects1, selects2 = robot.listen(keys.SELECT, "robot1"), robot.listen(keys.SELECT, "robot2")
    stop_stream = threading.Event()

    def stream() -> None:  # robot1 counts from 1, robot2 from 100000
        i = 1
        jpegs = {ns: [numbered_jpeg(k, color=c) for k in range(30)]
                 for ns, c in (("robot1", (200, 80, 40)), ("robot2", (40, 80, 200)))}
        while not stop_stream.is_set():
            robot.color(i, jpegs["robot1"][i % 30], ns="robot1")
            robot.color(100_000 + i, jpegs["robot2"][i % 30], ns="robot2")
            i += 1
            time.sleep(1 / 30)

    publisher = threading.Thread(target=stream, daemon=True)
    publisher.start()
    ui = Logged(tmp_path, "ui", "ui", "--listen", "127.0.0.1:0", "--set", 'robot.namespaces=["robot1", "robot2"]',
                *endpoint_overrides(port))
    try:
        serving = re.compile(r"^heeler ui: serving (http://127\.0\.0\.1:\d+/)$", re.M)
        assert wait_until(lambda: serving.search(ui.log.read_text()), 20), ui.tail()
        url = serving.search(ui.log.read_text()).group(1)
        with chromium.page() as page:
            page.goto(url)
            assert wait_page(page, "heeler.shown.color >= 3", 20)
            assert page.evaluate("heeler.robots") == ["robot1", "robot2"]
            assert page.evaluate("heeler.lastFrame.color.frame") < 100_000
            page.select_option("#robot", "robot2")
            assert wait_page(page, "heeler.lastFrame.color.frame > 100000", 10)
            assert "robot=robot2" in page.url
            rect = page.evaluate("(() => { const r = document.getElementById('color').getBoundingClientRect(); "
                                 "return {x: r.left, y: r.top, w: r.width}; })()")
            page.mouse.click(rect["x"] + rect["w"] / 2, rect["y"] + 10)
            assert wait_until(lambda: selects2, 5)
            assert selects2[0].u == 320 and selects1 == []
            assert page.errors == []  # type: ignore[attr-defined]
    finally:
        stop_stream.set()
        publisher.join()
        ui.stop()
        robot.close()


def target_msg(state: int, track_id: int, box: tuple[int, int, int, int], people: list[tuple[int, tuple, bool]]) -> Any:
    """A TargetState with people (track id, box, is_target), features set to simple known values."""
    def person(tid: int, b: tuple, is_target: bool) -> Any:
        return message(
            "heeler_msgs/msg/PersonFeatures", track_id=tid, u_min=b[0], v_min=b[1], u_max=b[2], v_max=b[3],
            distance_m=2.5, height_m=1.75, angle_h_deg=-5.0, color=0.875 if is_target else 0.125, height=1.0, location=0.5, iou=0.25,
            score=0.9 if is_target else 0.1, is_target=is_target)

    return message(m.TARGET_STATE, header=m.header(m.now_ns()), frame=1, state=state, track_id=track_id,
                   u_min=box[0], v_min=box[1], u_max=box[2], v_max=box[3], distance_m=2.5, angle_rad=-0.087,
                   confidence=0.9, people=[person(*p) for p in people])


PIXEL_JS = "Array.from(document.getElementById('color').getContext('2d').getImageData({u}, {v}, 1, 1).data)"


def pixel(page: Any, u: int, v: int) -> list[int]:
    return page.evaluate(PIXEL_JS.format(u=u, v=v))[:3]


def near(rgb: list[int], want: tuple[int, int, int], tol: int = 30) -> bool:
    return all(abs(a - b) <= tol for a, b in zip(rgb, want))


def test_boxes_target_green_others_red_last_tracked_yellow_and_the_features(chromium: SharedChromium,
                                                                            tmp_path: Path) -> None:
    """The overlay as in the paper's figures, drawn from the identifier's TargetState."""
    chromium_or_skip()
    port = free_port()
    cfg = config(port)
    robot = StandInRobot(cfg)
    grey = numbered_jpeg(0, color=(128, 128, 128))
    target_box, other_box = (100, 100, 200, 400), (400, 120, 480, 380)
    people = [(7, target_box, True), (9, other_box, False)]
    try:
        with ui_service(cfg) as ui, chromium.page() as page:
            page.goto(ui.url)

            def publish(state: int, track_id: int, box: tuple) -> None:
                robot.wires["robot1"].publish(keys.TARGET, target_msg(state, track_id, box, people))
                robot.color(1, grey)

            def until(expr: str, state: int, track_id: int, box: tuple) -> None:
                deadline = time.monotonic() + 15
                while not page.evaluate(expr) and time.monotonic() < deadline:
                    publish(state, track_id, box)
                    time.sleep(0.1)
                assert page.evaluate(expr)

            # Before the identifier says anything, the detector's boxes: all red.
            dets = detections_message(Detections(np.array([[300.0, 50.0, 360.0, 300.0]]), np.array([0.8])),
                                      stamp_ns=m.now_ns(), frame_id="camera")
            deadline = time.monotonic() + 15
            seen = "heeler.state.detections && heeler.shown.color > 1"
            while not page.evaluate(seen) and time.monotonic() < deadline:
                robot.wires["robot1"].publish(keys.DETECTIONS, dets)
                robot.color(1, grey)
                time.sleep(0.1)
            assert wait_page(page, f"(() => {{ const p = {PIXEL_JS.format(u=300, v=200)}; "
                                   "return p[0] > 200 && p[1] < 100; })()", 5)
            until("heeler.state.target && heeler.state.target.state === 'TRACKING' && heeler.shown.color > 1",
                  2, 7, target_box)
            publish(2, 7, target_box)
            time.sleep(0.3)
            green, red, yellow = (0x2E, 0xCC, 0x40), (0xFF, 0x41, 0x36), (0xFF, 0xDC, 0x00)
            assert near(pixel(page, 100, 250), green) and near(pixel(page, 200, 250), green)
            assert near(pixel(page, 400, 250), red) and near(pixel(page, 480, 250), red)
            assert near(pixel(page, 300, 250), (128, 128, 128))  # between them: the image
            assert page.inner_text("#target-state") == "TRACKING"
            assert page.inner_text("#target-track") == "#7"
            assert page.inner_text("#target-distance") == "2.50 m"
            rows = page.query_selector_all("#people tbody tr")
            assert len(rows) == 2 and rows[0].get_attribute("class") == "is-target"
            assert rows[0].inner_text().split("\t")[:6] == ["#7 ◀", "0.90", "0.88", "1.00", "0.50", "0.25"]
            page.screenshot(path=str(tmp_path / "tracking.png"))
            # Lost: the last tracked box turns yellow (dashed); the people stay red, none is the target.
            people = [(7, target_box, False), (9, other_box, False)]
            until("heeler.state.target.state === 'LOST'", 3, -1, (0, 0, 0, 0))
            publish(3, -1, (0, 0, 0, 0))
            time.sleep(0.3)
            edge = [pixel(page, u, 100) for u in range(104, 196, 2)]  # the top edge, right of the label
            assert any(near(p, yellow) for p in edge)
            assert near(pixel(page, 400, 250), red)
            assert page.errors == []  # type: ignore[attr-defined]
    finally:
        robot.close()
