"""``heeler track INPUT``: real TUD-Stadtmitte frames through the workstation's perception stage, as a video,
an image folder and a heeler bag; the annotated video, the TargetStates, and the ground-truth shares.

The long test runs the whole sequence once, selected as bench/tud_loop.py selects a person, and checks that
the command reports exactly the bench's figures for them, and that the video has one frame per input frame
(the issue's acceptance). The others use the first frames of the sequence, copied into the test's folder.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from bench import tud_loop
from common import keys
from common import messages as m
from common.camera import Intrinsics, camera_info
from common.cli import main as heeler
from common.codecs import ImageCodec
from common.config import load_config
from tests.conftest import data_path
from tests.recording_util import write_bag
from workstation_side.track import truth as gt
from workstation_side.track.sources import open_input

FEW = 12  # frames of the short inputs (the tracker confirms tracks from frame 2 on)


@pytest.fixture(scope="module")
def tud() -> Path:
    return data_path("tud_stadtmitte")  # skips with the reason when ../shared/data is absent


@pytest.fixture(scope="module")
def few(tud: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A MOTChallenge-like folder: the first FEW frames in frames/, their rows of gt.txt, a seqinfo.ini."""
    folder = tmp_path_factory.mktemp("few")
    (folder / "frames").mkdir()
    for n in range(1, FEW + 1):
        shutil.copy(tud / "frames" / f"{n:06d}.jpg", folder / "frames")
    rows = [r for r in (tud / "gt.txt").read_text().splitlines() if int(r.split(",")[0]) <= FEW]
    (folder / "gt.txt").write_text("\n".join(rows) + "\n")
    (folder / "seqinfo.ini").write_text("[Sequence]\nname=TUD-Stadtmitte\nframeRate=25\n")
    return folder


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = heeler(["track", *map(str, args), "--no-progress"])
    out, err = capsys.readouterr()
    return code, out, err


def lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def video_frames(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    return frames


@pytest.mark.slow
def test_tud_through_heeler_track_reports_the_in_loop_benchs_figures(tud: Path, tmp_path: Path, capsys) -> None:
    """The acceptance: the whole sequence through the command gives the bench's figures for the person it
    follows, and the annotated video opens in OpenCV with one frame per input frame."""
    images, truth = tud_loop.load(tud)
    # the paper mode: named, someone else and named-out-of-view all happen to person 2 there (docs/benches.md's
    # table); the identity mode names nobody while they are out of view
    paper = 'identifier.mode="paper"'
    cfg = tud_loop.sequence_config(load_config(None, overrides=[paper]), tud)  # the camera heeler track reads
    people = tud_loop.detected_people(cfg, images)
    person = 2
    bench = tud_loop.follow_person(cfg, person, images, people, truth)
    start = bench.selected_frame
    ids, boxes = people[start]
    track = int(ids[np.argmax(tud_loop.box_iou(truth[start][1][truth[start][0].tolist().index(person)], boxes))])
    code, out, _ = run(capsys, tud, "--track", f"{track}@{start}", "--gt", tud / "gt.txt", "--fps", "25",
                       "--out", tmp_path / "a.mp4", "--jsonl", tmp_path / "a.jsonl", "--set", paper)
    assert code == 0, out
    assert "179 frames, 640x480 at 25.00 fps (--fps)" in out
    states = lines(tmp_path / "a.jsonl")
    assert [s["input_frame"] for s in states] == list(range(1, 180))
    assert states[start - 1]["track_id"] == track and states[start - 1]["state_name"] in ("training", "tracking")
    assert f"the target is person {person} (selected at frame {start}, track {track})" in out
    assert f"in view in {bench.visible} frames" in out
    assert f"target named:  {bench.named / bench.visible:.3f} of those frames ({bench.named}); " \
           f"{bench.named_of_ceiling:.3f} of the {bench.ceiling} in which some track showed them" in out
    assert f"someone else:  {bench.wrong_of_visible:.3f} of those frames ({bench.wrong}:" in out
    assert f"someone named in {bench.wrong_unseen} frames while they were not in view" in out
    assert bench.named and bench.wrong and bench.wrong_unseen  # every count is exercised
    frames = video_frames(tmp_path / "a.mp4")
    assert len(frames) == 179 and frames[0].shape == (480, 640, 3)


def test_nearest_follows_the_tallest_central_person_and_draws_them_green(few: Path, tmp_path: Path, capsys) -> None:
    code, out, _ = run(capsys, few, "--nearest", "--gt", few / "gt.txt", "--out", tmp_path / "n.mp4",
                       "--jsonl", tmp_path / "n.jsonl")
    assert code == 0, out
    assert f"{FEW} frames, 640x480 at 25.00 fps (seqinfo.ini)" in out
    states = lines(tmp_path / "n.jsonl")
    assert len(states) == FEW
    assert [s["header"]["stamp"]["nanosec"] for s in states[:3]] == [40_000_000, 80_000_000, 120_000_000]
    first = next(s for s in states if s["state_name"] != "waiting")
    assert first["input_frame"] == 2  # frame 1 has no confirmed track yet
    # No depth: the nearest near the centre is the tallest box whose centre is in the middle half.
    central = [p for p in first["people"] if abs((p["u_min"] + p["u_max"]) / 2 - 320) <= 160]
    tallest = max(central, key=lambda p: p["v_max"] - p["v_min"])
    assert first["track_id"] == tallest["track_id"] and tallest["is_target"]
    who = gt.shown(np.array([first[k] for k in ("u_min", "v_min", "u_max", "v_max")]), gt.read_mot(few / "gt.txt")[2])
    assert f"the target is person {who} (selected at frame 2" in out
    # The video: one frame per input frame; the target's box drawn in the page's green, another's in red.
    frames = video_frames(tmp_path / "n.mp4")
    assert len(frames) == FEW
    last = states[-1]
    assert last["state_name"] == "tracking"
    mine = next(p for p in last["people"] if p["is_target"])
    other = next(p for p in last["people"] if not p["is_target"])
    assert edge_colour(frames[-1], mine) == pytest.approx((0x40, 0xCC, 0x2E), abs=45)  # BGR of #2ecc40
    assert edge_colour(frames[-1], other) == pytest.approx((0x36, 0x41, 0xFF), abs=45)  # BGR of #ff4136


def edge_colour(img: np.ndarray, p: dict[str, Any]) -> tuple[float, ...]:
    """The median colour along a box's left edge (below its label), as drawn in the video."""
    u = int(round(p["u_min"]))
    v0, v1 = int(p["v_min"]) + 30, int(p["v_max"]) - 5
    return tuple(float(c) for c in np.median(img[v0:v1, u - 1:u + 2].reshape(-1, 3), axis=0))


def test_cvml_ground_truth_gives_the_same_shares_as_mot(few: Path, tmp_path: Path, capsys) -> None:
    truth = gt.read_mot(few / "gt.txt")
    first = 7022  # CVML counts from the sequence's own first frame number
    xml = ["<?xml version='1.0'?>", "<dataset>"]
    for n, (ids, boxes) in sorted(truth.items()):
        xml.append(f'<frame number="{n - 1 + first}"><objectlist>')
        for i, (u0, v0, u1, v1) in zip(ids.tolist(), boxes):
            xml.append(f'<object id="{i}"><box xc="{(u0 + u1) / 2}" yc="{(v0 + v1) / 2}" w="{u1 - u0}" '
                       f'h="{v1 - v0}"/></object>')
        xml.append("</objectlist></frame>")
    (tmp_path / "gt.xml").write_text("\n".join(xml + ["</dataset>"]))
    cvml = gt.read_truth(tmp_path / "gt.xml")
    assert sorted(cvml) == sorted(truth)
    for n in truth:
        assert cvml[n][0].tolist() == truth[n][0].tolist()
        assert np.allclose(cvml[n][1], truth[n][1])
    shares = [run(capsys, few, "--track", "1@3", "--gt", g)[1].split("ground truth:")[1] for g in
              (few / "gt.txt", tmp_path / "gt.xml")]
    assert "the target is person" in shares[0] and shares[0] == shares[1]


def test_a_video_is_read_at_its_own_size_and_rate(few: Path, tmp_path: Path, capsys) -> None:
    video = tmp_path / "walk.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 12.5, (640, 480))
    for n in range(1, FEW + 1):
        writer.write(cv2.imread(str(few / "frames" / f"{n:06d}.jpg")))
    writer.release()
    code, out, _ = run(capsys, video, "--select", "400,200@3", "--out", tmp_path / "w.mp4",
                       "--jsonl", tmp_path / "w.jsonl")
    assert code == 0, out
    assert f"{FEW} frames, 640x480 at 12.50 fps (the video)" in out
    states = lines(tmp_path / "w.jsonl")
    assert states[1]["header"]["stamp"]["nanosec"] == 160_000_000  # frame 2 at 2 / 12.5 s
    chosen = states[2]
    assert chosen["state_name"] == "training"
    held = [p for p in chosen["people"] if p["u_min"] <= 400 <= p["u_max"] and p["v_min"] <= 200 <= p["v_max"]]
    smallest = min(held, key=lambda p: (p["u_max"] - p["u_min"]) * (p["v_max"] - p["v_min"]))
    assert chosen["track_id"] == smallest["track_id"]  # the click's person: the smallest box holding the pixel
    cap = cv2.VideoCapture(str(tmp_path / "w.mp4"))
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(12.5) and len(video_frames(tmp_path / "w.mp4")) == FEW


T0 = 1_700_000_000_000_000_000


def tud_bag(few: Path, path: Path, *, corrupt: int | None = None) -> None:
    """A heeler bag of the FEW frames at 25 fps: odometry, camera_info (fx 500), colour and a flat depth that
    grows by 100 mm a frame; the colour of frame ``corrupt`` is not a JPEG."""
    codec = ImageCodec(jpeg_quality=90)
    intr = Intrinsics(640, 480, 500.0, 500.0, 300.0, 250.0)
    rows = []
    for n in range(1, FEW + 1):
        st = T0 + n * 40_000_000
        color = codec.color_message(cv2.imread(str(few / "frames" / f"{n:06d}.jpg")), st, "camera")
        if n == corrupt:
            color = m.compressed_image(st, "camera", "jpeg", b"\xff\xd8 broken \xff\xd9")
        depth = np.full((480, 640), 2000 + 100 * n, np.uint16)
        for topic, msg in ((keys.ODOM, m.odometry(st - 5_000_000, "odom", "base_link", 0.01 * n, 0.0, 0.0, 0.25, 0.0)),
                           (keys.CAMERA_INFO, camera_info(intr, st, "camera")), (keys.COLOR, color),
                           (keys.DEPTH, codec.depth_message(depth, st, "camera"))):
            rows.append((topic.ros_name("robot1"), topic.type, st, m.encode(msg), None, n))
    write_bag(path, rows)


def test_a_heeler_bag_gives_its_camera_stamps_depth_and_odometry(few: Path, tmp_path: Path, capsys) -> None:
    tud_bag(few, tmp_path / "bag")
    t0 = T0
    source = open_input(tmp_path / "bag")
    assert (source.kind, source.width, source.height, source.frames) == ("bag", 640, 480, FEW)
    assert source.fps == pytest.approx(25.0)
    cam = source.camera_config(load_config(None)).camera
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (500.0, 500.0, 300.0, 250.0)  # the bag's camera, not the default
    frames = list(source)
    assert [f.frame.stamp_ns for f in frames] == [t0 + n * 40_000_000 for n in range(1, FEW + 1)]
    assert all(f.frame.depth is not None and int(f.frame.depth[0, 0]) == 2000 + 100 * f.number for f in frames)
    assert all(len(f.odometry) == 1 for f in frames)  # each frame's odometry comes with it
    code, out, _ = run(capsys, tmp_path / "bag", "--nearest", "--jsonl", tmp_path / "b.jsonl")
    assert code == 0, out
    states = lines(tmp_path / "b.jsonl")
    assert len(states) == FEW
    tracked = [s for s in states if s["state_name"] in ("training", "tracking")]
    assert tracked and all(s["distance_m"] is not None for s in tracked)  # the depth reached the identifier


@pytest.mark.parametrize("args, says", [
    (["--select", "12@3"], "expected X,Y@FRAME"),
    (["--track", "x@3"], "expected ID@FRAME"),
    (["--track", "3@0"], "frames count from 1"),
    (["--nearest", "--depth", "/nonexistent"], "--depth"),
    (["--nearest", "--fps", "0"], "--fps 0.0"),
    (["--nearest", "--gt", "/nonexistent/gt.txt"], "no such ground-truth file"),
])
def test_bad_arguments_are_one_line_and_exit_2(few: Path, capsys, args: list[str], says: str) -> None:
    code, _, err = run(capsys, few, *args)
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err


def test_a_missing_input_and_a_track_never_seen(few: Path, tmp_path: Path, capsys) -> None:
    code, _, err = run(capsys, tmp_path / "nothing", "--nearest")
    assert code == 2 and "no such file or folder" in err
    code, out, err = run(capsys, few, "--track", "999@2", "--jsonl", tmp_path / "x.jsonl")
    assert code == 1 and "nobody was selected" in err
    assert {s["state_name"] for s in lines(tmp_path / "x.jsonl")} == {"waiting"}


def test_the_folders_calibration_gives_the_camera_but_a_setting_asked_for_by_name_wins(
        tud: Path, tmp_path: Path, capsys) -> None:
    folder = tmp_path / "calibrated"
    (folder / "frames").mkdir(parents=True)
    for n in (1, 2):
        shutil.copy(tud / "frames" / f"{n:06d}.jpg", folder / "frames")
    shutil.copy(tud / "calib.xml", folder)
    code, out, _ = run(capsys, folder, "--nearest", "--fps", "25")
    assert code == 0, out
    from_file = next(line for line in out.splitlines() if line.startswith("camera from"))
    assert "fx 2454.6" in from_file and "pitched down 2.18°" in from_file
    code, out, _ = run(capsys, folder, "--nearest", "--fps", "25", "--set", "camera.pitch_deg=3.5")
    assert code == 0, out
    asked = next(line for line in out.splitlines() if line.startswith("camera from"))
    assert "fx 2454.6" in asked and "pitched down 3.50°" in asked


def test_the_lost_targets_last_box_is_drawn_yellow_until_someone_is_tracked_again() -> None:
    from tests.ui_util import message
    from workstation_side.track.annotate import Annotator

    def state(code: int, track: int, box: tuple[int, ...], people: list[tuple[int, tuple, bool]]) -> Any:
        return message(m.TARGET_STATE, header=m.header(1), frame=1, state=code, track_id=track, u_min=box[0],
                       v_min=box[1], u_max=box[2], v_max=box[3], confidence=0.5,
                       people=[message("heeler_msgs/msg/PersonFeatures", track_id=t, u_min=b[0], v_min=b[1],
                                       u_max=b[2], v_max=b[3], score=0.5, is_target=is_t) for t, b, is_t in people])

    grey = np.full((480, 640, 3), 128, np.uint8)
    mine, other = (100, 100, 200, 400), (400, 120, 480, 380)
    draw = Annotator()
    tracking = draw.draw(grey, state(2, 7, mine, [(7, mine, True), (9, other, False)]), 1)
    assert tuple(tracking[300, 100]) == (0x40, 0xCC, 0x2E) and tuple(tracking[300, 400]) == (0x36, 0x41, 0xFF)
    lost = draw.draw(grey, state(3, -1, (0, 0, 0, 0), [(9, other, False)]), 2)
    left_edge = lost[150:400, 99:102].reshape(-1, 3)
    assert (left_edge == (0x00, 0xDC, 0xFF)).all(axis=1).any()  # dashed yellow where the target was
    assert not (left_edge == (0x40, 0xCC, 0x2E)).all(axis=1).any()
    waiting = draw.draw(grey, state(0, -1, (0, 0, 0, 0), []), 3)  # cleared: nothing is the target's any more
    assert not (waiting[150:400, 99:102].reshape(-1, 3) == (0x00, 0xDC, 0xFF)).all(axis=1).any()


def test_an_unreadable_image_is_counted_and_dropped_and_the_numbering_kept(few: Path, tmp_path: Path,
                                                                           capsys) -> None:
    folder = tmp_path / "broken"
    shutil.copytree(few / "frames", folder)
    (folder / "000005.jpg").write_bytes(b"\xff\xd8 not a jpeg")
    code, out, _ = run(capsys, folder, "--nearest", "--fps", "25", "--jsonl", tmp_path / "b.jsonl")
    assert code == 0, out
    assert "dropped 1 bad inputs" in out
    states = lines(tmp_path / "b.jsonl")
    assert [s["input_frame"] for s in states] == [n for n in range(1, FEW + 1) if n != 5]
    assert states[4]["header"]["stamp"]["nanosec"] == 240_000_000  # frame 6 is still at 6 / 25 s


def test_a_bag_image_that_does_not_decode_is_counted_and_dropped(few: Path, tmp_path: Path) -> None:
    tud_bag(few, tmp_path / "bag", corrupt=4)
    source = open_input(tmp_path / "bag")
    frames = list(source)
    assert [f.frame.stamp_ns for f in frames] == [T0 + n * 40_000_000 for n in range(1, FEW + 1) if n != 4]
    assert source.bad.total == 1 and source.unpaired == 0
