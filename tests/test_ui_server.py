"""The UI server on real Zenoh (loopback) and a real WebSocket/HTTP client: what the page receives and sends."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys
import time
from typing import Any

import aiohttp
import cv2
import numpy as np
import pytest

from common import keys
from common import messages as m
from common.codecs import ImageCodec
from common.transport import Wire
from tests.conftest import REPO
from tests.ui_util import StandInRobot, config, free_port, numbered_jpeg, ui_service, wait_until
from workstation_side.ui import framing


@pytest.fixture
def port() -> int:
    return free_port()


class PageClient:
    """What a page does over the WebSocket, in asyncio: watch a robot, collect frames and JSON."""

    def __init__(self, session: aiohttp.ClientSession, ws: aiohttp.ClientWebSocketResponse) -> None:
        self.session, self.ws = session, ws
        self.frames: list[framing.ImageFrame] = []
        self.json: list[dict[str, Any]] = []

    async def receive(self, until: Any, timeout_s: float = 10.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not until() and time.monotonic() < deadline:
            try:
                msg = await self.ws.receive(timeout=0.2)
            except asyncio.TimeoutError:
                continue
            if msg.type == aiohttp.WSMsgType.BINARY:
                self.frames.append(framing.unpack(msg.data))
            elif msg.type == aiohttp.WSMsgType.TEXT:
                self.json.append(json.loads(msg.data))
            else:
                break

    def of_type(self, kind: str) -> list[dict[str, Any]]:
        return [j for j in self.json if j["type"] == kind]


async def open_page(url: str, robot: str | None = None, streams: tuple[str, ...] = ("color",)) -> PageClient:
    """Connect as a page does; with ``robot``, also wait for the hello and watch that robot's ``streams``."""
    session = aiohttp.ClientSession()
    page = PageClient(session, await session.ws_connect(url + "ws"))
    if robot is not None:
        await page.receive(lambda: page.of_type("hello"))
        await page.ws.send_json({"op": "watch", "robot": robot, "streams": list(streams)})
    return page


def run(coro: Any) -> Any:
    return asyncio.run(asyncio.wait_for(coro, 60))


def test_frames_pass_through_untouched_and_credit_bounds_what_is_in_flight(port: int) -> None:
    cfg = config(port, "ui.credit=2")
    robot = StandInRobot(cfg)
    jpegs = {i: numbered_jpeg(i) for i in range(1, 200)}
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> None:
                page = await open_page(ui.url)
                await page.receive(lambda: page.of_type("hello"))
                hello = page.of_type("hello")[0]
                assert hello["robots"] == ["robot1"] and hello["config"]["credit"] == 2
                await page.ws.send_json({"op": "watch", "robot": "robot1", "streams": ["color"]})
                frame = 1
                while not page.frames and frame < 150:  # until the robot knows the UI's subscription
                    robot.color(frame, jpegs[frame], stamp_ns=1_700_000_000_000_000_000 + frame * 1_000_000)
                    frame += 1
                    await page.receive(lambda: page.frames, timeout_s=0.05)
                first = page.frames[0]
                assert first.stream == "color" and first.scale == 1.0
                assert first.jpeg == jpegs[first.frame]  # the robot's own bytes, frame counter from the wire
                assert first.stamp_ms == 1_700_000_000_000.0 + first.frame
                # Without an ack no more than `credit` frames are in flight, however many the robot sends.
                for _ in range(10):
                    robot.color(frame, jpegs[frame])
                    frame += 1
                    await page.receive(lambda: False, timeout_s=0.03)
                await page.receive(lambda: False, timeout_s=0.3)
                assert len(page.frames) == 2
                # One ack, one more frame: the newest, not the next in line.
                await page.ws.send_json({"op": "ack", "stream": "color"})
                await page.receive(lambda: len(page.frames) == 3, timeout_s=3)
                assert len(page.frames) == 3 and page.frames[2].frame == frame - 1
                assert ui.server.feeds["robot1"].watching("color") == 1
                await page.ws.close()
                await page.session.close()

            run(scenario())
            assert wait_until(lambda: ui.server.feeds["robot1"].watching("color") == 0, 3)
    finally:
        robot.close()


def test_commands_reach_the_robot_over_zenoh(port: int) -> None:
    cfg = config(port)
    robot = StandInRobot(cfg)
    selects, estops, resumes = robot.listen(keys.SELECT), robot.listen(keys.ESTOP), robot.listen(keys.RESUME)
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> list[tuple[int, str]]:
                out = []
                async with aiohttp.ClientSession() as s:
                    for path, body in [("select", {"mode": "pixel", "u": 410, "v": 233}), ("estop", {"engage": True}),
                                       ("estop", {"engage": False}), ("select", {"mode": "clear"}), ("resume", {}),
                                       ("select", {"mode": "pixel", "u": 5}), ("estop", {"engage": "yes"}),
                                       ("launch", {})]:
                        async with s.post(f"{ui.url}api/robots/robot1/{path}", json=body) as r:
                            out.append((r.status, await r.text()))
                    async with s.post(f"{ui.url}api/robots/robot9/estop", json={"engage": True}) as r:
                        out.append((r.status, await r.text()))
                return out

            time.sleep(0.3)  # the robot's subscriptions reach the UI's session
            replies = run(scenario())
        assert [code for code, _ in replies] == [200, 200, 200, 200, 200, 400, 400, 404, 404]
        assert json.loads(replies[0][1])["published"] == "robot1/target/select"
        assert "v must be a number" in replies[5][1] and "engage must be true or false" in replies[6][1]
        assert "robot1" in replies[8][1]
        assert wait_until(lambda: len(selects) == 2 and len(estops) == 2 and len(resumes) == 1, 5)
        assert (selects[0].mode, selects[0].u, selects[0].v) == (0, 410, 233)
        assert selects[1].mode == 3
        assert [e.data for e in estops] == [True, False]
        assert resumes[0].reason == m.RESUME_MANUAL
    finally:
        robot.close()


def test_read_only_ui_refuses_commands(port: int) -> None:
    cfg = config(port, "ui.read_only=true")
    robot = StandInRobot(cfg)
    estops = robot.listen(keys.ESTOP)
    try:
        with ui_service(cfg) as ui:
            async def post() -> int:
                async with aiohttp.ClientSession() as s:
                    async with s.post(f"{ui.url}api/robots/robot1/estop", json={"engage": True}) as r:
                        return r.status

            assert run(post()) == 403
            time.sleep(0.3)
        assert estops == []
    finally:
        robot.close()


def test_state_depth_and_status_reach_the_page(port: int) -> None:
    cfg = config(port, "ui.depth_fps=30", "ui.depth_max_m=4.0")
    robot = StandInRobot(cfg)
    depth_mm = np.zeros((48, 64), np.uint16)
    depth_mm[:, 32:] = 1000  # right half at 1 m, left half no depth
    codec = ImageCodec()
    wire = robot.wires["robot1"]
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> PageClient:
                page = await open_page(ui.url, "robot1", ("depth",))
                wanted = lambda: page.frames and page.of_type("status") and page.of_type("odom")  # noqa: E731
                for i in range(100):
                    if wanted():
                        break
                    wire.publish(keys.DEPTH, codec.depth_message(depth_mm, m.now_ns(), "camera"), frame=i)
                    wire.publish(keys.STATUS, m.diagnostic_array(m.now_ns(), [m.diagnostic_status(
                        "robot/safety", 1, "e-stop engaged by topic", {"estop": "engaged"})]))
                    wire.publish(keys.ODOM, m.odometry(m.now_ns(), "odom", "base", 1.25, 0.5, 0.0, 0.2, 0.0))
                    await page.receive(wanted, timeout_s=0.1)
                await page.ws.close()
                await page.session.close()
                return page

            page = run(scenario())
            assert ui.server.feeds["robot1"].depth_views >= 1
        depth = page.frames[0]
        assert depth.stream == "depth"
        img = cv2.imdecode(np.frombuffer(depth.jpeg, np.uint8), cv2.IMREAD_COLOR)
        assert img.shape == (48, 64, 3)
        assert img[:, :28].max() < 40  # no depth: black (JPEG noise aside)
        b, g, r = img[:, 36:].reshape(-1, 3).mean(axis=0)
        assert r > 100 and r > b  # 1 m of 4 m: the near (red) end of the map
        status = page.of_type("status")[-1]
        assert status["robot"] == "robot1" and status["data"]["robot/safety"]["values"]["estop"] == "engaged"
        assert page.of_type("odom")[-1]["data"]["x"] == 1.25
    finally:
        robot.close()


def test_reencoded_color_is_scaled_and_says_so(port: int) -> None:
    cfg = config(port, "ui.jpeg_passthrough=false", "ui.reencode_scale=0.5")
    robot = StandInRobot(cfg)
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> PageClient:
                page = await open_page(ui.url, "robot1", ("color",))
                for i in range(1, 100):
                    if page.frames:
                        break
                    robot.color(i, numbered_jpeg(i))
                    await page.receive(lambda: page.frames, timeout_s=0.05)
                await page.session.close()
                return page

            page = run(scenario())
        f = page.frames[0]
        assert f.scale == 0.5
        assert cv2.imdecode(np.frombuffer(f.jpeg, np.uint8), cv2.IMREAD_COLOR).shape == (240, 320, 3)
    finally:
        robot.close()


def test_each_browser_sees_the_robot_it_chose(port: int) -> None:
    cfg = config(port, 'robot.namespaces=["robot1", "robot2"]')
    robot = StandInRobot(cfg, ("robot1", "robot2"))
    estops2 = robot.listen(keys.ESTOP, "robot2")
    estops1 = robot.listen(keys.ESTOP, "robot1")
    try:
        with ui_service(cfg, ("robot1", "robot2")) as ui:
            async def scenario() -> tuple[PageClient, PageClient]:
                one, two = await open_page(ui.url, "robot1"), await open_page(ui.url, "robot2")
                for i in range(1, 150):
                    if len(one.frames) >= 2 and len(two.frames) >= 2:
                        break
                    robot.color(i, numbered_jpeg(i), ns="robot1")
                    robot.color(10_000 + i, numbered_jpeg(10_000 + i), ns="robot2")
                    for page in (one, two):
                        await page.ws.send_json({"op": "ack", "stream": "color"})
                        await page.receive(lambda: False, timeout_s=0.02)
                async with aiohttp.ClientSession() as s:
                    async with s.post(f"{ui.url}api/robots/robot2/estop", json={"engage": True}) as r:
                        assert r.status == 200
                for page in (one, two):
                    await page.session.close()
                return one, two

            time.sleep(0.3)
            one, two = run(scenario())
        assert one.frames and all(f.frame < 10_000 for f in one.frames)
        assert two.frames and all(f.frame > 10_000 for f in two.frames)
        assert wait_until(lambda: len(estops2) == 1, 5) and estops1 == []
    finally:
        robot.close()


def test_a_bad_image_is_counted_and_the_stream_goes_on(port: int) -> None:
    cfg = config(port)
    robot = StandInRobot(cfg)
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> PageClient:
                page = await open_page(ui.url, "robot1", ("color",))
                bad = ui.server.feeds["robot1"].wire.bad_input.counts
                for i in range(1, 200):
                    if page.frames and bad:
                        break
                    robot.color(i, b"not a jpeg at all")
                    await page.receive(lambda: False, timeout_s=0.03)  # images are latest-only: let it be taken
                    robot.color(1000 + i, numbered_jpeg(i))
                    await page.ws.send_json({"op": "ack", "stream": "color"})
                    await page.receive(lambda: False, timeout_s=0.03)
                await page.session.close()
                return page

            page = run(scenario())
            bad = ui.server.feeds["robot1"].wire.bad_input.counts
        assert page.frames and all(f.frame >= 1000 for f in page.frames)
        assert bad.get("robot1/camera/color/image_raw/compressed", 0) >= 1
    finally:
        robot.close()


def test_a_port_in_use_is_one_clear_error(port: int) -> None:
    import socket

    from common.errors import ConfigError
    from workstation_side.ui.service import UiService

    cfg = config(port)
    robot = StandInRobot(cfg)
    wire = Wire.open(cfg, "ui")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]
        try:
            with pytest.raises(ConfigError, match=f"ui: port = {busy}: cannot serve the page on 127.0.0.1:{busy}"):
                UiService(cfg.ui, {"robot1": wire}, host="127.0.0.1", port=busy).start()
        finally:
            wire.close()
            robot.close()
    proc = subprocess.run([sys.executable, "-m", "common.cli", "workstation", "--ui", "localhost"], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "expected HOST:PORT" in proc.stderr and "Traceback" not in proc.stderr


def test_malformed_browser_messages_are_counted_and_the_page_goes_on(port: int) -> None:
    cfg = config(port)
    robot = StandInRobot(cfg)
    try:
        with ui_service(cfg) as ui:
            async def scenario() -> PageClient:
                page = await open_page(ui.url)
                await page.receive(lambda: page.of_type("hello"))
                for junk in ("not json", "[1, 2]", '{"op": "watch", "streams": 5}', '{"no": "op"}'):
                    await page.ws.send_str(junk)
                await page.ws.send_json({"op": "ping", "t": 12.5})
                await page.receive(lambda: page.of_type("pong"))
                await page.session.close()
                return page

            page = run(scenario())
            assert ui.server.bad_input.counts == {"browser": 4}
        assert page.of_type("pong")[0]["t"] == 12.5
    finally:
        robot.close()
