"""Properties of the safety layer over arbitrary cmd_vel streams and LiDAR scans (hypothesis).

Commands are any floats: ±NaN (the sign bit set too), ±inf, subnormals, ±0.0, huge values. Scans
look at a static world of a few obstacles; each beam reads what REP 117 allows a sensor to say
there — the true range, NaN (not measured), -inf or a range below range_min (too close), and +inf or
beyond range_max where nothing is in range — and some scans have non-finite geometry. Whatever
arrives, the layer's output must be finite, follow the acceleration ramps, stop when commands or
scans are stale, never move toward a known obstacle inside the stop zone and respect the slow cap;
and a non-finite command must act exactly as if it had never been sent.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common import messages as m
from common.config.robot import SafetySection
from common.ramps import approach, clamp, ramp
from robot_side.base.kinematic import VelocityRamp
from common.config.robot import BaseSection
from robot_side.safety.layer import MAX_RAMP_DT_S, SafetyLayer
from robot_side.safety.zones import Pose2D

CFG = SafetySection(watchdog_s=0.3, footprint_front_m=0.25, footprint_rear_m=0.25, footprint_width_m=0.5,
                    zone_margin_m=0.05, stop_zone_m=0.5, slow_zone_m=1.0, slow_speed=0.25, scan_timeout_s=0.5,
                    accel_linear=1.0, decel_linear=2.0, accel_angular=3.0)
BEAMS = 360
INC = 2 * math.pi / BEAMS
RANGE_MIN, RANGE_MAX = 0.15, 12.0
EPS = 1e-9
NEG_NAN = math.copysign(math.nan, -1.0)
SPECIAL = [math.nan, NEG_NAN, math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e308,
           -1e308]

any_float = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
                      st.floats(-2.0, 2.0))

# A world: obstacles at (beam, range); many of them close, so the zones are exercised.
obstacle = st.tuples(st.integers(0, BEAMS - 1), st.floats(0.16, 2.0))
world = st.lists(obstacle, max_size=6, unique_by=lambda o: o[0])

# One step: time passes, maybe a command, maybe a scan (a corruption mode and a seed for its beams).
SCAN_MODES = ("true", "noisy", "arc", "bad_geometry")
step = st.tuples(st.floats(0.001, 0.2), st.one_of(st.none(), st.tuples(any_float, any_float)),
                 st.one_of(st.none(), st.tuples(st.sampled_from(SCAN_MODES), st.integers(0, 2**32 - 1))))


def _beam_xy(beams: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame points of ranges on beams, computed as the layer does (float32 ranges, mount at the origin)."""
    ang = -math.pi + INC * np.asarray(beams, dtype=np.float64)
    r64 = np.asarray(r, dtype=np.float32).astype(np.float64)
    return r64 * np.cos(ang), r64 * np.sin(ang)


def _scan(obstacles: list[tuple[int, float]], mode: str, seed: int) -> tuple[object, set[int]]:
    """A scan of the world and the obstacle beams it measured truly (their returns refresh the memory)."""
    rng = np.random.default_rng(seed)
    true = np.full(BEAMS, np.inf, dtype=np.float32)
    for b, r in obstacles:
        true[b] = r
    ranges = true.copy()
    has = np.isfinite(true)
    if mode in ("noisy", "arc"):
        pick = rng.integers(0, 4, BEAMS)
        # where an obstacle is: the truth, not measured, too close (-inf, or below range_min incl. 0, -0, subnormal)
        near = np.array([math.nan, -math.inf, 0.0, -0.0, 5e-45, -1.0, 0.1], dtype=np.float32)
        # where nothing is in range: +inf, beyond range_max, not measured, too close
        free = np.array([math.inf, RANGE_MAX * 2, math.nan, -math.inf, 0.0, 1e-45], dtype=np.float32)
        ranges = np.where(has & (pick > 0), near[rng.integers(0, len(near), BEAMS)], ranges)
        ranges = np.where(~has & (pick > 0), free[rng.integers(0, len(free), BEAMS)], ranges)
    if mode == "arc":  # one arc measured, NaN elsewhere
        start, width = int(rng.integers(0, BEAMS)), int(rng.integers(1, 90))
        arc = (np.arange(BEAMS) - start) % BEAMS < width
        ranges = np.where(arc, ranges, np.float32(np.nan))
    geometry = dict(angle_min=-math.pi, angle_increment=INC, range_min=RANGE_MIN, range_max=RANGE_MAX)
    if mode == "bad_geometry":
        name = ("angle_min", "angle_increment", "range_min", "range_max")[int(rng.integers(0, 4))]
        geometry[name] = float(rng.choice([math.nan, NEG_NAN, math.inf, -math.inf]))
        if name == "range_max" and geometry[name] == math.inf:
            geometry[name] = math.nan  # +inf is a valid range_max (no upper limit)
    scan = m.laser_scan(0, "laser", ranges=ranges, **geometry)
    measured = set() if mode == "bad_geometry" else {b for b, _r in obstacles if ranges[b] == true[b]}
    return scan, measured


def _known_in_zones(obstacles, last_seen: dict[int, float], t: float) -> dict[str, bool]:
    """Which zones hold an obstacle the layer has been shown within scan_timeout_s."""
    out = {"front_stop": False, "rear_stop": False, "front_slow": False, "rear_slow": False}
    known = [(b, r) for b, r in obstacles if t - last_seen.get(b, -math.inf) <= CFG.scan_timeout_s]
    if not known:
        return out
    x, y = _beam_xy(np.array([b for b, _ in known]), np.array([r for _, r in known]))
    half = CFG.footprint_width_m / 2 + CFG.zone_margin_m
    for side, edge, sign in (("front", CFG.footprint_front_m, 1.0), ("rear", CFG.footprint_rear_m, -1.0)):
        ahead = sign * x - edge
        beside = np.abs(y) <= half
        out[f"{side}_stop"] = bool(((ahead > 0) & (ahead <= CFG.stop_zone_m) & beside).any())
        out[f"{side}_slow"] = bool(((ahead > 0) & (ahead <= CFG.slow_zone_m) & beside).any())
    return out


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(obstacles=world, steps=st.lists(step, min_size=1, max_size=60))
def test_whatever_arrives_the_output_is_finite_ramped_stale_safe_and_never_toward_a_stop_zone_obstacle(
        obstacles, steps):
    layer = SafetyLayer(CFG, lidar_mount=Pose2D())
    twin = SafetyLayer(CFG, lidar_mount=Pose2D())  # shown the same, minus the non-finite commands
    t, prev_t = 0.0, None
    prev = (0.0, 0.0)
    last_seen: dict[int, float] = {}
    last_scan = last_cmd = -math.inf
    finite_peak = (0.0, 0.0)
    for dt, cmd, scan_spec in steps:
        t += dt
        if scan_spec is not None:
            scan, measured = _scan(obstacles, *scan_spec)
            accepted = layer.on_scan(scan, t)
            twin.on_scan(scan, t)
            assert accepted == (scan_spec[0] != "bad_geometry")
            if accepted:
                last_scan = t
                last_seen.update({b: t for b in measured})
        if cmd is not None:
            vx_in, wz_in = cmd
            layer.on_cmd_vel(vx_in, wz_in, t)
            if math.isfinite(vx_in) and math.isfinite(wz_in):
                twin.on_cmd_vel(vx_in, wz_in, t)
                last_cmd = t
                finite_peak = (max(finite_peak[0], abs(vx_in)), max(finite_peak[1], abs(wz_in)))
        d = layer.decide(t)
        e = twin.decide(t)
        vx, wz = d.vx, d.wz
        # finite, and exactly what the layer decides when the non-finite commands never came
        assert math.isfinite(vx) and math.isfinite(wz), (vx, wz)
        assert (vx, wz, d.stopped) == (e.vx, e.wz, e.stopped), (d, e)
        # never more than any finite command asked for
        assert abs(vx) <= finite_peak[0] + EPS and abs(wz) <= finite_peak[1] + EPS
        # stale commands or scans: a stop
        if t - last_cmd > CFG.watchdog_s or t - last_scan > CFG.scan_timeout_s:
            assert d.stopped and (vx, wz) == (0.0, 0.0), (d, t - last_cmd, t - last_scan)
        # the ramps: a step is at most what the acceleration allows over the (capped) time since the last one;
        # stops and zone limits may only take speed off (toward zero, never past it)
        ramp_dt = 0.0 if prev_t is None else min(t - prev_t, MAX_RAMP_DT_S)
        for now, before, up, down in ((vx, prev[0], CFG.accel_linear, CFG.decel_linear),
                                      (wz, prev[1], CFG.accel_angular, CFG.accel_angular)):
            cut = now * before >= 0.0 and abs(now) <= abs(before)
            assert cut or abs(now - before) <= max(up, down) * ramp_dt + EPS, (now, before, ramp_dt)
            if now * before > 0.0 and abs(now) > abs(before):
                assert abs(now) - abs(before) <= up * ramp_dt + EPS, (now, before, ramp_dt)
        # the zones, against the obstacles the layer has been shown
        zones = _known_in_zones(obstacles, last_seen, t)
        assert not (vx > 0.0 and zones["front_stop"]), (vx, zones, obstacles)
        assert not (vx < 0.0 and zones["rear_stop"]), (vx, zones, obstacles)
        assert not (vx > CFG.slow_speed + EPS and zones["front_slow"]), (vx, zones)
        assert not (vx < -CFG.slow_speed - EPS and zones["rear_slow"]), (vx, zones)
        prev, prev_t = (vx, wz), t


def test_a_non_finite_command_is_refused_counted_and_named_in_the_stop_reason():
    layer = SafetyLayer(CFG)
    assert layer.on_cmd_vel(0.3, 0.0, 0.0)
    for i, bad in enumerate([(NEG_NAN, 0.0), (math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (0.0, -math.inf)]):
        assert not layer.on_cmd_vel(*bad, 0.05 * (i + 1))
    d = layer.decide(0.4)
    assert d.stopped and d.stop_reason == "watchdog: no valid cmd_vel for 0.40 s (limit 0.30 s; 5 non-finite refused)"
    st_ = layer.status()
    assert m.status_values(st_)["refused:cmd_vel"] == "5" and st_.level == 1


@settings(max_examples=500, deadline=None)
@given(value=any_float, limit=st.floats(0.0, 10.0), current=any_float, step_=any_float)
def test_clamps_and_ramps_never_pass_on_a_non_finite_value(value, limit, current, step_):
    out = clamp(value, limit)
    assert math.isfinite(out) and abs(out) <= limit
    if not math.isfinite(value):
        assert out == 0.0  # not ±limit: NaN is no command, never full speed
    for out in (approach(current, value, step_), ramp(current, value, step_, step_)):
        assert math.isfinite(out)
        if not math.isfinite(value):  # no target: toward a stop
            assert abs(out) <= abs(current) or not math.isfinite(current)


@given(vx=any_float, wz=any_float)
def test_the_simulated_bodies_ramp_brakes_on_a_non_finite_command(vx, wz):
    base = BaseSection()
    r = VelocityRamp(base)
    r.drive(0.8, 1.0)
    v = (0.5, 0.5)
    r.drive(vx, wz)
    for _ in range(10):
        v = r.step(*v, 0.02)
        assert math.isfinite(v[0]) and math.isfinite(v[1])
        assert abs(v[0]) <= base.max_linear and abs(v[1]) <= base.max_angular
    if not (math.isfinite(vx) and math.isfinite(wz)):
        assert r.braking and r.want == (0.0, 0.0)
