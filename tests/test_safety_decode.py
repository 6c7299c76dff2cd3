"""Finite or nothing at decode: payloads whose numbers are not numbers are bad input, counted per key and dropped."""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np
import pytest

from common import keys
from common import messages as m
from common.config import load_config
from common.errors import DecodeError
from common.transport import BadInput, Wire, decode_checked
from tests.conftest import free_port, wait_until

NAN, INF = math.nan, math.inf
NEG_NAN = math.copysign(math.nan, -1.0)


def _person(**kw):
    f = dict(track_id=3, u_min=10.0, v_min=20.0, u_max=60.0, v_max=200.0, distance_m=NAN, height_m=NAN,
             angle_h_deg=NAN, color=NAN, height=NAN, location=NAN, iou=NAN, score=NAN, is_target=False)
    f.update(kw)
    return m.msg_class("heeler_msgs/msg/PersonFeatures")(**f)


def _target(people=(), **kw):
    f = dict(header=m.header(1), frame=1, state=2, track_id=3, u_min=10.0, v_min=20.0, u_max=60.0, v_max=200.0,
             distance_m=NAN, angle_rad=NAN, confidence=NAN, people=list(people), target_height_m=NAN, frames_lost=0,
             selection_epoch=0, predicted=False)
    f.update(kw)
    return m.msg_class(m.TARGET_STATE)(**f)


def _odometry_with(**orientation):
    msg = m.odometry(1, "odom", "base_link", 0.0, 0.0, 0.0, 0.0, 0.0)
    for k, v in orientation.items():
        setattr(msg.pose.pose.orientation, k, v)
    return msg


def _select(mode: int):
    return m.msg_class(m.SELECT_TARGET)(header=m.header(1), mode=mode, u=2**32 - 1, v=0, track_id=-1)


def _scan(ranges, **kw):
    geometry = dict(angle_min=-math.pi, angle_increment=2 * math.pi / len(ranges), range_min=0.15, range_max=12.0)
    geometry.update(kw)
    return m.laser_scan(1, "laser", ranges=np.asarray(ranges, dtype=np.float32), **geometry)


def _detections(size_x: float):
    from workstation_side.detection.messages import detections_message
    from workstation_side.detection.types import Detections

    msg = detections_message(Detections(np.array([[10.0, 20.0, 60.0, 200.0]]), np.array([0.9])), stamp_ns=1,
                             frame_id="cam")
    msg.detections[0].bbox.size_x = size_x
    return msg


ACCEPTED = {
    "twist": m.twist(0.3, -0.2),
    "twist subnormal and -0": m.twist(5e-324, -0.0),
    "odometry": m.odometry(1, "odom", "base_link", 1.0, 2.0, 0.5, 0.3, 0.1),
    "target with unknown (NaN) measurements": _target([_person()]),
    "target with measured people": _target([_person(distance_m=2.0, height_m=1.7, color=0.4)], distance_m=2.0,
                                           angle_rad=-0.1, confidence=0.8),
    "select a pixel outside any image (perception finds nobody there)": _select(0),
    "scan with REP 117 readings": _scan([NAN, INF, -INF, 0.0, 1.0, 20.0]),
    "scan without upper range limit": _scan([1.0, INF], range_max=INF),
    "detections": _detections(50.0),
}

REFUSED = {
    "twist -NaN": (m.twist(NEG_NAN, 0.0), "linear.x = nan"),
    "twist NaN turn": (m.twist(0.0, NAN), "angular.z = nan"),
    "twist +inf": (m.twist(INF, 0.0), "linear.x = inf"),
    "odometry NaN position": (m.odometry(1, "odom", "base_link", NAN, 0.0, 0.0, 0.0, 0.0), "pose.pose.position.x"),
    "odometry NaN yaw": (m.odometry(1, "odom", "base_link", 0.0, 0.0, NAN, 0.0, 0.0), "pose.pose.orientation.z"),
    "odometry inf quaternion": (_odometry_with(w=INF), "pose.pose.orientation.w = inf"),
    "odometry NaN speed": (m.odometry(1, "odom", "base_link", 0.0, 0.0, 0.0, NAN, 0.0), "twist.twist.linear.x"),
    "target infinite distance": (_target(distance_m=INF), "distance_m = inf (must be finite or NaN"),
    "target -inf angle": (_target(angle_rad=-INF), "angle_rad = -inf"),
    "target NaN box": (_target(u_max=NAN), "u_max = nan (must be finite)"),
    "target person's NaN box": (_target([_person(), _person(v_min=NEG_NAN)]), "people[1].v_min"),
    "target person's infinite height": (_target([_person(height_m=INF)]), "people[0].height_m = inf"),
    "select unknown mode": (_select(7), "mode = 7"),
    "scan NaN increment": (_scan([1.0, 2.0], angle_increment=NAN), "angle_increment = nan"),
    "scan NaN range_max": (_scan([1.0, 2.0], range_max=NAN), "range_max = nan"),
    "scan negative range_min": (_scan([1.0, 2.0], range_min=-1.0), "range_min = -1.0 is negative"),
    "detections NaN size": (_detections(NAN), "detections[0].bbox.size_x = nan"),
}


@pytest.mark.parametrize("name", list(ACCEPTED))
def test_finite_and_meaningful_messages_decode(name):
    msg = ACCEPTED[name]
    assert decode_checked(m.encode(msg), msg.__msgtype__) is not None


@pytest.mark.parametrize("name", list(REFUSED))
def test_messages_whose_numbers_are_not_numbers_are_refused_naming_the_field(name):
    msg, field = REFUSED[name]
    with pytest.raises(DecodeError, match=None) as err:
        decode_checked(m.encode(msg), msg.__msgtype__)
    assert field in str(err.value), str(err.value)


def test_bad_input_is_counted_per_source_and_logged_at_most_once_per_period(caplog):
    bad = BadInput(log_period_s=60.0, logger=logging.getLogger("t"))
    with caplog.at_level(logging.WARNING, logger="t"):
        for _ in range(50):
            bad.record("robot1/cmd_vel", "x")
        bad.record("robot1/odom", "y")
    assert bad.counts == {"robot1/cmd_vel": 50, "robot1/odom": 1}
    assert [r.getMessage()[:40] for r in caplog.records] == ["dropped 1 bad input(s) from robot1/cmd_v",
                                                             "dropped 1 bad input(s) from robot1/odom "]


def test_over_zenoh_non_finite_payloads_never_reach_the_handler_and_are_counted_per_key():
    port = free_port()
    cfg = load_config(None, overrides=[f'zenoh.robot.listen=["tcp/127.0.0.1:{port}"]',
                                       f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]'])
    rx = Wire.open(cfg, "robot")
    tx = Wire.open(cfg, "workstation")
    try:
        got: dict[str, list] = {t.name: [] for t in (keys.CMD_VEL, keys.ODOM, keys.TARGET)}
        for topic in (keys.CMD_VEL, keys.ODOM, keys.TARGET):
            rx.subscribe(topic, lambda msg, info, name=topic.name: got[name].append(msg))
        good = {keys.CMD_VEL: m.twist(0.1, 0.0), keys.ODOM: ACCEPTED["odometry"], keys.TARGET: _target()}
        bad = {keys.CMD_VEL: m.twist(NEG_NAN, 0.0), keys.ODOM: REFUSED["odometry NaN speed"][0],
               keys.TARGET: _target(distance_m=INF)}
        assert wait_until(lambda: tx.publisher(keys.CMD_VEL).has_subscribers, 10)
        for _ in range(5):
            for topic in good:
                tx.publish(topic, bad[topic])
        for topic in good:
            tx.publish(topic, good[topic])
        assert wait_until(lambda: all(len(v) == 1 for v in got.values()), 10), {k: len(v) for k, v in got.items()}
        time.sleep(0.2)
        assert {k: len(v) for k, v in got.items()} == {k: 1 for k in got}  # only the good one of each
        assert rx.bad_input.counts == {rx.key(t): 5 for t in good}
        assert math.isfinite(got["cmd_vel"][0].linear.x)
    finally:
        tx.close()
        rx.close()


def test_the_decode_checks_follow_the_message_definitions():
    """Every field a check names exists in its type (a renamed field would silently stop being checked)."""
    from common import finite

    for typename, fields in ((m.TWIST, finite._TWIST), (m.ODOMETRY, finite._ODOMETRY)):
        msg = m.decode(m.encode(ACCEPTED["odometry"] if typename == m.ODOMETRY else ACCEPTED["twist"]), typename)
        for f in fields:
            from operator import attrgetter

            assert isinstance(attrgetter(f)(msg), float), f
    target_fields = {f.name for f in dataclasses.fields(_target())}
    assert set(finite._BOX) | set(finite._TARGET_UNKNOWN_OK) <= target_fields
    person_fields = {f.name for f in dataclasses.fields(_person())}
    assert set(finite._BOX) | set(finite._PERSON_UNKNOWN_OK) <= person_fields
