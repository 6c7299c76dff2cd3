"""The lockstep runner: the simulator and any stages on one simulated clock, in one process.

No wire and no threads: a discrete-event loop fires the base tick (``base.rate_hz``),
odometry (``base.odom_rate_hz``), LiDAR scans (``sim.lidar_rate_hz``) and camera frames
(``camera.fps``) at their simulated times, in that order at equal times. Every message goes
through a wire-less :class:`common.stage.Bus` whose clock is the simulated clock, so stages
run exactly as in the processes; ``cmd_vel`` from any stage goes through the robot's
:class:`SafetyLayer` (watchdog on the simulated clock) into the sim base. The same seed
gives the same run, and it runs as fast as the stages allow.

    runner = LockstepRunner(cfg, [my_stage, ...])
    result = runner.run(seconds=10.0)          # or frames=..., until=lambda frame: ...
    print(result.realtime_factor)

Two hosts (placement): ``LockstepRunner(cfg, robot_stages, workstation_stages=[...], encode=True)``
gives the robot and the workstation a Bus each, joined by a :class:`HostLink` that CDR-encodes
and decodes every message crossing between them — exactly what the wire would carry, images
as JPEG and compressedDepth — and counts the bytes per topic and direction. That is the one
encoded path (it tests the codecs); without ``encode`` images go to both hosts decoded, and every
message that CDR would give back unchanged (the truth is built so) by reference, uncounted: what
makes lockstep fast.

Only what a consumer takes is rendered: no color or depth image when no stage or tap of either
host takes the frames (an oracle-only run needs just the truth, and so the id buffer).
"""

from __future__ import annotations

import collections
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

from common import keys
from common import messages as m
from common.camera import Intrinsics, camera_info
from common.codecs import ImageCodec
from common.config import HeelerConfig
from common.frames import FRAME, CameraFrame
from common.keys import Topic
from common.stage import Bus, Stage
from robot_side.base.loop import BaseLoop
from robot_side.devices import lidar_mount
from robot_side.safety.layer import SafetyLayer
from robot_side.sim.devices import SimBase
from robot_side.sim.robot import Collision
from robot_side.sim.world import SimFrame, SimWorld

_NS = 1_000_000_000
START_NS = 1_000 * _NS  # simulated epoch of a run's stamps


@dataclass
class LockstepResult:
    """What a run did, and how fast."""

    frames: int
    scans: int
    sim_s: float
    wall_s: float
    collisions: list[Collision] = field(default_factory=list)
    last_truth: Any = None

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else float("inf")


# What a workstation shows its operator whatever runs where (the UI subscribes to these).
WATCHED = (keys.TARGET, keys.DETECTIONS, keys.ODOM)


class _LinkPublisher:
    """One topic of one host to the other: encode, count, decode, deliver there."""

    def __init__(self, link: "HostLink", topic: Topic, far: Bus, direction: str) -> None:
        self.link, self.topic, self.far, self.direction = link, topic, far, direction
        self.by_reference = not link.counted and (topic.name in link.exact or m.cdr_exact(topic.type))

    @property
    def has_subscribers(self) -> bool:
        return self.far.consumes(self.topic) or self.topic.name in self.link.watched.get(self.direction, ())

    def publish(self, msg: Any, *, frame: int | None = None) -> int:
        key = (self.direction, self.topic.name)
        if self.by_reference:
            self.link.messages[key] += 1
            self.far.receive(self.topic, msg)
            return 0
        t0 = time.perf_counter()
        data = m.encode(msg)
        self.link.bytes[key] += len(data)
        self.link.messages[key] += 1
        decoded = m.decode(data, self.topic.type)
        self.link.wall_s += time.perf_counter() - t0
        self.far.receive(self.topic, decoded)
        return len(data)


class _LinkEnd:
    """What one host's Bus has as its wire: the far host, through the link."""

    def __init__(self, link: "HostLink", far: Bus, direction: str) -> None:
        self.link, self.far, self.direction = link, far, direction
        self._pubs: dict[str, _LinkPublisher] = {}

    def publisher(self, topic: Topic) -> _LinkPublisher:
        if topic.name not in self._pubs:
            self._pubs[topic.name] = _LinkPublisher(self.link, topic, self.far, self.direction)
        return self._pubs[topic.name]


class HostLink:
    """The network between the robot's and the workstation's Bus in lockstep, with byte counts.

    A message crosses when the far host consumes its topic (a stage input or a tap) or watches it
    (``watched``: what the workstation's operator view subscribes to regardless of placement).
    ``counted`` False: a message that CDR would give back unchanged (:func:`common.messages.cdr_exact`,
    or a topic in ``exact``, built as the wire carries it) crosses as the same object, neither coded
    nor counted; the far host sees what it would have decoded, and the rest is coded as before.
    """

    def __init__(self, robot: Bus, workstation: Bus, *, watched: Sequence[Topic] = WATCHED,
                 counted: bool = True, exact: Sequence[Topic] = ()) -> None:
        self.watched = {"robot→workstation": {t.name for t in watched}}
        self.counted = counted
        self.exact = {t.name for t in exact}
        self.bytes: collections.Counter[tuple[str, str]] = collections.Counter()
        self.messages: collections.Counter[tuple[str, str]] = collections.Counter()
        self.wall_s = 0.0  # spent encoding and decoding
        robot.wire = _LinkEnd(self, workstation, "robot→workstation")  # type: ignore[assignment]
        workstation.wire = _LinkEnd(self, robot, "workstation→robot")  # type: ignore[assignment]

    def total(self, *, exclude: Sequence[Topic] = ()) -> int:
        """Bytes that crossed, both directions, leaving out ``exclude`` (e.g. the simulator's own truth)."""
        skip = {t.name for t in exclude}
        return sum(n for (_d, name), n in self.bytes.items() if name not in skip)


class LockstepRunner:
    """Advances a SimWorld and a list of stages together, frame by frame."""

    def __init__(self, cfg: HeelerConfig, stages: Iterable[Stage] = (), *, world: SimWorld | None = None,
                 encode: bool = False, start_ns: int = START_NS,
                 workstation_stages: Iterable[Stage] | None = None, timed: bool = False) -> None:
        """``stages`` run on the robot. ``encode``: publish JPEG/PNG COLOR and DEPTH messages (as the robot
        does; add a FramePairer stage where they are used) instead of decoded frames on ``local/camera/frame``.
        ``workstation_stages`` (even empty): a second host, linked to the robot's by a :class:`HostLink`.
        ``timed``: the buses also time each stage and tap (:attr:`timing`)."""
        self.cfg = cfg
        self.world = world or SimWorld.from_config(cfg)
        self.start_ns = start_ns
        self.now_ns = start_ns
        self.bus = Bus(None, clock_ns=lambda: self.now_ns, timed=timed)
        for stage in stages:
            self.bus.add(stage)
        self.bus.produces(keys.COLOR, keys.DEPTH, FRAME, keys.SCAN, keys.ODOM, keys.SIM_TRUTH, keys.CAMERA_INFO)
        self.workstation_bus: Bus | None = None
        self.link: HostLink | None = None
        if workstation_stages is not None:
            self.workstation_bus = Bus(None, clock_ns=lambda: self.now_ns, timed=timed)
            for stage in workstation_stages:
                self.workstation_bus.add(stage)
            # Encoded: everything crosses as CDR, counted. Else what CDR would give back unchanged is handed
            # over as it is (odom, cmd_vel, and the truth and the scan, built wire-exact), and the rest is coded.
            self.link = HostLink(self.bus, self.workstation_bus, counted=encode, exact=(keys.SIM_TRUTH, keys.SCAN))
        self.safety = SafetyLayer(cfg.safety, lidar_mount=lidar_mount(cfg.lidar) if cfg.lidar.kind != "none" else None)
        self.base = SimBase(self.world)
        self.base_loop = BaseLoop(None, self.base, self.safety, cfg.base)  # type: ignore[arg-type]  # tick() only
        self.bus.tap(keys.CMD_VEL, self._on_cmd_vel)
        self.codec = ImageCodec.from_config(cfg.codecs) if encode else None
        self.intrinsics = Intrinsics.from_config(cfg.camera)
        # Event -> rate; dict order is the order at equal times. Event k of a kind is at round(k / rate).
        rates = {"base": cfg.base.rate_hz, "odom": cfg.base.odom_rate_hz, "scan": cfg.sim.lidar_rate_hz,
                 "frame": cfg.camera.fps}
        self._events = list(rates)
        self._rates = list(rates.values())
        self._count = [1] * len(self._events)  # first events one period after the start
        self._next_ns = [round(_NS / r) for r in self._rates]
        self._last_base_ns = 0
        self.frames = 0
        self.scans = 0
        self.last_frame: SimFrame | None = None
        # Wall seconds per part of the simulation: base (ticks), odom, scan, render (the renderer itself),
        # truth (the rest of a frame's simulation), camera (encoding images); stages: :attr:`timing`.
        self.sim_timing: collections.Counter[str] = collections.Counter()
        self.images: tuple[bool, bool] = (True, True)  # (color, depth) rendered: what a consumer takes
        self._started = False

    @property
    def sim_s(self) -> float:
        return (self.now_ns - self.start_ns) / _NS

    @property
    def sim_wall_s(self) -> float:
        """Wall time spent simulating (kinematics, scans, rendering), not in the stages."""
        t = self.sim_timing
        return t["base"] + t["scan"] + t["render"] + t["truth"]

    @property
    def timing(self) -> collections.Counter[str]:
        """Wall seconds: the simulation's parts, the link's coding, and (``timed``) each stage and tap."""
        out = collections.Counter(self.sim_timing)
        for bus in (self.bus, self.workstation_bus):
            if bus is not None and bus.timing is not None:
                out.update(bus.timing)
        if self.link is not None:
            out["link"] += self.link.wall_s
        return out

    def _consumed(self, topic: Topic) -> bool:
        return any(bus is not None and bus.consumes(topic) for bus in (self.bus, self.workstation_bus))

    def _on_cmd_vel(self, msg: Any) -> None:
        self.safety.on_cmd_vel(float(msg.linear.x), float(msg.angular.z), self.sim_s)

    def _start(self) -> None:
        self._started = True
        cam = self.cfg.camera
        if self.codec is not None:
            self.images = (self._consumed(keys.COLOR), self._consumed(keys.DEPTH))
        else:
            self.images = (self._consumed(FRAME),) * 2
        self.bus.publish(keys.CAMERA_INFO, camera_info(self.intrinsics, self.now_ns, cam.frame_id))

    def step(self) -> SimFrame:
        """Run events up to and including the next camera frame; return that frame."""
        if not self._started:
            self._start()
        timing, nxt = self.sim_timing, self._next_ns
        while True:
            k = nxt.index(min(nxt))  # the first of the earliest
            t = nxt[k]
            self._count[k] += 1
            nxt[k] = round(self._count[k] * _NS / self._rates[k])
            self.now_ns = self.start_ns + t
            name = self._events[k]
            if name == "frame":
                return self._frame()
            t0 = time.perf_counter()
            if name == "base":
                self.base_loop.tick(self.sim_s, (t - self._last_base_ns) / _NS)
                self._last_base_ns = t
                timing["base"] += time.perf_counter() - t0
                continue
            if name == "odom":
                s = self.base_loop.state
                topic, msg = keys.ODOM, m.odometry(self.now_ns, self.cfg.base.odom_frame, self.cfg.base.base_frame,
                                                   s.x, s.y, s.yaw, s.vx, s.wz)
            else:
                self.scans += 1
                topic, msg = keys.SCAN, self.world.scan(self.now_ns)
                self.safety.on_scan(msg, self.sim_s)
            timing[name] += time.perf_counter() - t0
            self.bus.publish(topic, msg)

    def _frame(self) -> SimFrame:
        t0 = time.perf_counter()
        color, depth = self.images
        rendered0 = self.world.render_wall_s
        f = self.world.render(self.now_ns, color=color, depth=depth)
        render_s = self.world.render_wall_s - rendered0
        t1 = time.perf_counter()
        self.sim_timing["render"] += render_s
        self.sim_timing["truth"] += t1 - t0 - render_s
        self.frames += 1
        self.last_frame = f
        self.bus.publish(keys.SIM_TRUTH, f.truth)  # before the images, so an oracle has it in time
        cam = self.cfg.camera
        if self.codec is not None:
            # Depth first: a FramePairer then pairs on the color, even before it has seen any depth.
            if depth:
                self._publish_encoded(keys.DEPTH, self.codec.depth_message, f.depth_mm)
            if color:
                self._publish_encoded(keys.COLOR, self.codec.color_message, f.color)
        elif color:  # decoded frames are local to a host: hand them to both (no bytes counted for them)
            frame = CameraFrame(self.now_ns, f.frame, f.color, f.depth_mm, cam.frame_id)
            self.bus.publish(FRAME, frame)
            if self.workstation_bus is not None:
                self.workstation_bus.publish(FRAME, frame)
        return f

    def _publish_encoded(self, topic: Topic, encode: Callable[[Any, int, str], Any], image: Any) -> None:
        t0 = time.perf_counter()
        msg = encode(image, self.now_ns, self.cfg.camera.frame_id)
        self.sim_timing["camera"] += time.perf_counter() - t0
        self.bus.publish(topic, msg)

    def run(self, *, frames: int | None = None, seconds: float | None = None,
            until: Callable[[SimFrame], bool] | None = None,
            on_frame: Callable[[SimFrame], None] | None = None) -> LockstepResult:
        """Step until ``frames`` frames, ``seconds`` of simulated time, ``until(frame)``, or the scenario's end."""
        limit_s = seconds if seconds is not None else (None if frames is not None or until is not None
                                                       else self.world.scenario.spec.duration_s)
        t0 = time.perf_counter()
        sim0, frames0 = self.sim_s, self.frames
        while True:
            f = self.step()
            if on_frame is not None:
                on_frame(f)
            if frames is not None and self.frames - frames0 >= frames:
                break
            if limit_s is not None and self.sim_s - sim0 >= limit_s - 1e-9:
                break
            if until is not None and until(f):
                break
        wall = time.perf_counter() - t0
        return LockstepResult(self.frames - frames0, self.scans, self.sim_s - sim0, wall,
                              list(self.world.robot.collisions), f.truth)


def run_stages(cfg: HeelerConfig, stages: Sequence[Stage], **run_kwargs: Any) -> LockstepResult:
    """One call: a runner over ``[sim]``'s world with these stages, run to the scenario's end (or as told)."""
    return LockstepRunner(cfg, stages).run(**run_kwargs)
