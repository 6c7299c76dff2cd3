"""The UI's pure parts: message views, the depth colour map, frame layout, commands, [ui] config."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from common import messages as m
from common.config import load_config
from common.depth_colors import depth_colormap
from common.errors import ConfigError
from tests.conftest import REPO
from tests.ui_util import message
from workstation_side.detection.messages import detections_message
from workstation_side.detection.types import Detections
from workstation_side.ui import framing, palette, views
from workstation_side.ui.commands import BadCommand, estop_command, select_command
from workstation_side.ui.service import parse_address

NAN = float("nan")


def person(track_id: int, box: tuple[float, float, float, float], *, is_target: bool = False, **kw: float) -> object:
    values = dict(distance_m=NAN, height_m=NAN, angle_h_deg=NAN, color=NAN, height=NAN, location=NAN, iou=NAN,
                  score=0.0)
    values.update(kw)
    u0, v0, u1, v1 = box
    return message("heeler_msgs/msg/PersonFeatures", track_id=track_id, u_min=u0, v_min=v0, u_max=u1, v_max=v1,
                   is_target=is_target, **values)


def target_state(state: int, track_id: int, box: tuple[float, ...], people: list, **kw: float) -> object:
    u0, v0, u1, v1 = box
    return message(m.TARGET_STATE, header=m.header(1_700_000_000_250_000_000), frame=42, state=state,
                   track_id=track_id, u_min=u0, v_min=v0, u_max=u1, v_max=v1, distance_m=kw.get("distance_m", NAN),
                   angle_rad=kw.get("angle_rad", NAN), confidence=kw.get("confidence", 0.0), people=people)


def test_target_view_names_the_state_and_turns_unknowns_into_null() -> None:
    msg = target_state(2, 7, (100, 50, 180, 400), [
        person(7, (100, 50, 180, 400), is_target=True, distance_m=2.5, color=0.875, height=1.0, location=0.5,
               iou=0.25, score=0.9),
        person(9, (300, 60, 360, 390), score=0.125),  # no depth: distance and height unknown
    ], distance_m=2.5, angle_rad=math.radians(-12.0), confidence=0.75)
    view = views.target_view(msg)
    json.dumps(view, allow_nan=False)  # the browser's JSON.parse takes no NaN
    assert view["state"] == "TRACKING" and view["track_id"] == 7 and view["frame"] == 42
    assert view["stamp_ms"] == 1_700_000_000_250.0
    assert view["box"] == [100.0, 50.0, 180.0, 400.0]
    assert view["angle_deg"] == -12.0 and view["distance_m"] == 2.5 and view["confidence"] == 0.75
    target, other = view["people"]
    assert target["is_target"] and target["color"] == 0.875 and target["iou"] == 0.25 and target["score"] == 0.9
    assert not other["is_target"] and other["distance_m"] is None and other["color"] is None and other["score"] == 0.125


def test_target_view_without_a_target() -> None:
    view = views.target_view(target_state(0, -1, (0, 0, 0, 0), []))
    assert view["state"] == "WAITING" and view["box"] is None and view["distance_m"] is None and view["people"] == []
    assert views.target_view(target_state(3, 4, (0, 0, 0, 0), []))["state"] == "LOST"


def test_detections_view_keeps_boxes_scores_and_track_ids() -> None:
    dets = Detections(np.array([[10.0, 20.0, 110.0, 320.0], [200.0, 30.0, 260.0, 300.0]]), np.array([0.9, 0.5]))

    class Track:  # what detections_message reads of a tracker's track
        def __init__(self, index: int, track_id: int) -> None:
            self.detection_index, self.track_id, self.misses = index, track_id, 0

    msg = m.decode(m.encode(detections_message(dets, stamp_ns=5_000_000, frame_id="camera", tracks=[Track(1, 12)])),
                   m.DETECTION2D_ARRAY)
    view = views.detections_view(msg)
    assert view["stamp_ms"] == 5.0
    assert [b["box"] for b in view["boxes"]] == [[10.0, 20.0, 110.0, 320.0], [200.0, 30.0, 260.0, 300.0]]
    assert [b["track_id"] for b in view["boxes"]] == [None, 12]
    assert [b["score"] for b in view["boxes"]] == [0.9, 0.5]


def test_scan_view_no_return_is_null() -> None:
    scan = m.laser_scan(0, "laser", angle_min=-math.pi, angle_increment=math.pi / 2,
                        ranges=np.array([1.0, np.inf, 0.05, 2.25]), range_min=0.15, range_max=12.0)
    view = views.scan_view(scan)
    assert view["ranges"] == [1.0, None, None, 2.25]  # inf: no return; 0.05: under range_min
    assert view["angle_min"] == pytest.approx(-math.pi) and view["angle_increment"] == pytest.approx(math.pi / 2)


def test_odom_view_in_degrees() -> None:
    view = views.odom_view(m.odometry(0, "odom", "base", 1.5, -2.0, math.radians(90.0), 0.3, -0.1))
    assert (view["x"], view["y"], view["yaw_deg"], view["vx"], view["wz"]) == (1.5, -2.0, 90.0, 0.3, -0.1)


def test_status_view_one_entry_per_name() -> None:
    arr = m.diagnostic_array(0, [m.diagnostic_status("robot/safety", 1, "e-stop engaged", {"estop": "engaged"}),
                                 m.diagnostic_status("robot/base", 0, "ok", {"vx": 0.0})])
    view = views.status_view(arr, 123.0)
    assert view["robot/safety"] == {"level": 1, "message": "e-stop engaged", "values": {"estop": "engaged"},
                                    "received_ms": 123.0}
    assert set(view) == {"robot/safety", "robot/base"}


def test_depth_colormap_near_red_far_blue_invalid_black() -> None:
    depth = np.array([[0, 500, 5500]], np.uint16)  # none, 0.5 m, 5.5 m of a 6 m scale
    bgr = depth_colormap(depth, max_m=6.0)
    assert bgr[0, 0].tolist() == [0, 0, 0]
    b_near, _, r_near = bgr[0, 1].astype(int)
    b_far, _, r_far = bgr[0, 2].astype(int)
    assert r_near > 150 > b_near and b_far > r_far


def test_one_depth_colour_map_everywhere() -> None:
    """The simulator's contact sheet and looks colour depth as the page does (they ran opposite ways)."""
    from robot_side.sim.looks import depth_view

    depth = np.tile(np.arange(0, 8000, 16, dtype=np.uint16), (4, 1))
    assert np.array_equal(depth_view(depth, max_mm=8000), depth_colormap(depth, max_m=8.0))
    b_near, _, r_near = depth_view(depth)[0, 40].astype(int)  # 0.64 m
    assert r_near > 150 > b_near
    # The page's legend: a gradient from near (red) to far (blue) in the same map's colours.
    css = (REPO / "workstation_side" / "ui" / "static" / "style.css").read_text()
    stops = re.search(r"\.turbo \{[^}]*linear-gradient\(to right, ([^)]*)\)", css).group(1).split(", ")
    first, last = (tuple(int(c[i:i + 2], 16) for i in (1, 3, 5)) for c in (stops[0], stops[-1]))
    assert first[0] > first[2] and last[2] > last[0]  # red near, blue far


def test_the_pages_overlay_colours_are_the_palettes() -> None:
    """heeler track's videos draw people in the page's colours: both read workstation_side/ui/palette.py's."""
    app_js = (REPO / "workstation_side" / "ui" / "static" / "app.js").read_text()
    found = re.search(r'const COLORS = \{target: "(#\w+)", last: "(#\w+)", other: "(#\w+)"\};', app_js)
    assert found and found.groups() == (palette.TARGET, palette.LAST, palette.OTHER)
    assert palette.bgr("#2ecc40") == (0x40, 0xCC, 0x2E)


def test_frame_layout_matches_the_page() -> None:
    frame = framing.ImageFrame("depth", 2**32 + 5, 1_700_000_000_123.5, 1_700_000_000_140.25, 0.5, b"\xff\xd8jpeg")
    data = frame.pack()
    assert len(data) == framing.HEADER.size + 6
    back = framing.unpack(data)
    assert back == framing.ImageFrame("depth", 5, 1_700_000_000_123.5, 1_700_000_000_140.25, 0.5, b"\xff\xd8jpeg")
    app_js = (REPO / "workstation_side" / "ui" / "static" / "app.js").read_text()
    assert f"const HEADER_BYTES = {framing.HEADER.size};" in app_js
    assert re.search(r'STREAM_NAMES = \{1: "color", 2: "depth"\}', app_js)
    with pytest.raises(ValueError):
        framing.unpack(b"\x07" + bytes(40))


def test_select_command_builds_select_target() -> None:
    topic, msg = select_command({"mode": "pixel", "u": 321.4, "v": 77})
    assert topic.name == "target/select"
    assert (msg.mode, msg.u, msg.v) == (0, 321, 77)
    assert select_command({"mode": "track", "track_id": 12})[1].track_id == 12
    assert select_command({"mode": "clear"})[1].mode == 3
    assert select_command({"mode": "nearest"})[1].mode == 2
    m.encode(msg)  # a real SelectTarget


@pytest.mark.parametrize("body", [{"mode": "pixel", "u": -1, "v": 3}, {"mode": "pixel", "u": "x", "v": 3},
                                  {"mode": "pixel", "u": 3}, {"mode": "teleport"}, {"mode": "track"},
                                  {"mode": "pixel", "u": True, "v": 1}])
def test_select_command_refuses_bad_requests(body: dict) -> None:
    with pytest.raises(BadCommand):
        select_command(body)


def test_estop_command() -> None:
    assert estop_command({"engage": True})[1].data is True
    assert estop_command({"engage": False})[1].data is False
    with pytest.raises(BadCommand):
        estop_command({"engage": 1})


def test_ui_config_defaults_and_bounds() -> None:
    cfg = load_config(None)
    assert (cfg.ui.host, cfg.ui.port, cfg.ui.max_fps, cfg.ui.jpeg_passthrough) == ("127.0.0.1", 8080, 30.0, True)
    with pytest.raises(ConfigError, match="ui.port"):
        load_config(None, overrides=["ui.port=70000"])
    with pytest.raises(ConfigError, match="ui.reencode_scale"):
        load_config(None, overrides=["ui.reencode_scale=2.0"])


def test_parse_address() -> None:
    assert parse_address("127.0.0.1:8080") == ("127.0.0.1", 8080)
    assert parse_address("[::1]:0") == ("::1", 0)
    for bad in ("8080", "host:", "host:99999", ":80"):
        with pytest.raises(ConfigError, match="HOST:PORT"):
            parse_address(bad)
