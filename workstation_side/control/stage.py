"""The follow controller stage: the target's distance and angle in, cmd_vel out, continuously.

While a target is selected (following or searching), a command goes out on every ``target``
message and on odometry whenever the last one is older than ``1 / rate_hz`` — so the robot's
watchdog (0.3 s) stays fed while perception is alive, and the base stops when it is not. Idle
(nothing selected, or perception silent) it sends one zero and then nothing: not in command. Limits and acceleration come from ``[control]``; the robot's
safety layer applies its own on top.

Its clock is the robot's, read from the stamps of what it judges (:class:`common.clock.StampTime`): a
sighting is timed by its frame's stamp, the present by the newest stamp (odometry's, normally), never by
when a message happened to arrive. So a loaded workstation whose frames come late and unevenly does not
see the target walk faster or slower, and a simulated world slowed down to what the workstation keeps up
does not run the search or target timeouts out early. In lockstep the stamps
are the simulated clock, so nothing changes there.
"""

from __future__ import annotations

import math
from typing import Any, Iterable

from common import keys
from common import messages as m
from common.camera import CameraModel
from common.clock import StampTime
from common.config import HeelerConfig
from common.ramps import ramp
from common.stage import Output
from common.status import OK, WARN
from workstation_side.control.free_space import FreeSpace
from workstation_side.control.geometry import distance_from_box
from workstation_side.control.states import Idle, Sight, State
from workstation_side.control.trail import Pose, PoseHistory, TargetMotion, Trail
from workstation_side.perception.messages import has_target, state_name

MAX_RAMP_DT_S = 0.2  # a gap in the inputs must not turn into one big step of the command
OUTLIER_SLACK_M = 0.3  # a sighting may be this much off the last one whatever the time between them
WALKING_MIN_SPEED = 0.2  # m/s: slower than this when last seen, it was standing (no way it was walking)
WALKING_ON_S = 2.0  # the search looks toward where the target's last walk leads this long after


class FollowController:
    """Stage: TargetState (and odometry, for the rate; the LiDAR scan, for the search) in, geometry_msgs/Twist on
    cmd_vel out."""

    name = "control"
    inputs = (keys.TARGET, keys.ODOM, keys.SCAN)
    outputs = (keys.CMD_VEL,)

    def __init__(self, cfg: HeelerConfig) -> None:
        self.cfg = cfg.control
        self.camera = CameraModel.from_config(cfg.camera)
        self.state: State = Idle()
        self.command = (0.0, 0.0)
        self.commands = 0
        self.estimated = 0          # target messages whose distance was estimated from the box
        self.outliers = 0           # sightings refused: the target would have moved impossibly fast
        self._msg_s: float | None = None
        self._selected = False
        self._seen_s = -math.inf
        self._angle = math.nan
        self._distance = math.nan
        self._distance_s = -math.inf
        self._seen_now = False
        self._sent_s: float | None = None
        self._epoch = 0
        self.clock = StampTime()        # the robot's time, from the stamps of the messages judged
        self.poses = PoseHistory()      # from odometry; without it the robot steers straight at the target
        self.trail = Trail()
        self.motion = TargetMotion()
        self.free = FreeSpace(cfg)      # from the LiDAR scan; without it the search goes by odometry alone

    def handle(self, topic: Any, msg: Any, now_ns: int) -> Iterable[Output]:
        """``now_ns`` (when the message arrived) is not used: the stamps are the clock (module docstring)."""
        stamp_ns = m.stamp_ns(msg.header.stamp)
        if topic.name == keys.SCAN.name:
            self._take_scan(msg, stamp_ns)
            return ()  # the scan informs the search; commands go out on the target and odometry
        if self.clock.advance(stamp_ns):
            self._forget_times()
        now = self.clock.now_ns / 1e9
        if topic.name == keys.TARGET.name:
            self._observe(msg, stamp_ns / 1e9)
        else:
            p = msg.pose.pose
            self.poses.add(m.stamp_ns(msg.header.stamp),
                           Pose(float(p.position.x), float(p.position.y), m.yaw_of(p.orientation)))
            if self._sent_s is not None and now - self._sent_s < 0.5 / self.cfg.rate_hz:  # odometry jitters
                return ()
        was_idle = isinstance(self.state, Idle)
        twist = self._step(now)
        if was_idle and isinstance(self.state, Idle):
            return ()  # idle: not in command (a driver by hand may be); the one zero went out on entering it
        return [(keys.CMD_VEL, twist)]

    def _forget_times(self) -> None:
        """The robot's clock started over (a new run): what was timed on the old one is of another run."""
        self._msg_s, self._sent_s = None, None
        self._seen_s = self._distance_s = -math.inf
        self.trail.clear()
        self.motion.clear()
        self.free.clear()

    def _take_scan(self, msg: Any, stamp_ns: int) -> None:
        """Keep the scan's returns in the odometry frame, placed from the robot's pose when it was measured."""
        pose = self.poses.at(stamp_ns)
        if pose is not None:
            self.free.take(msg, pose, stamp_ns / 1e9)

    def _observe(self, msg: Any, now: float) -> None:
        """``now``: the stamp of the frame the message judged."""
        self._msg_s = now
        self._selected = state_name(msg) != "waiting"
        if int(msg.selection_epoch) != self._epoch:  # a new selection: the old trail is someone else's
            self._epoch = int(msg.selection_epoch)
            self.trail.clear()
            self.motion.clear()
        self._seen_now = has_target(msg)
        if not self._seen_now:
            return
        self._seen_s = now
        self._angle = float(msg.angle_rad)
        d = float(msg.distance_m)
        if not math.isfinite(d) and self.cfg.estimate_distance:
            d = distance_from_box(self.camera, (msg.u_min, msg.v_min, msg.u_max, msg.v_max), float(msg.target_height_m))
            self.estimated += math.isfinite(d)
        if not math.isfinite(d):
            return
        pose = self.poses.at(m.stamp_ns(msg.header.stamp))  # where the robot was when the frame was taken
        point = pose.to_world(d, d * math.tan(self._angle)) if pose is not None else None
        last = self.trail.last
        if point is not None and last is not None and \
                math.dist(point, last) > OUTLIER_SLACK_M + self.cfg.max_target_speed * (now - self._distance_s):
            self.outliers += 1
            return
        self._distance, self._distance_s = d, now
        if point is not None:
            self.motion.add(now, point)
            if self.cfg.trail:
                self.trail.add(*point)

    @property
    def pose(self) -> Pose | None:
        """The latest odometry pose."""
        return self.poses.latest

    def sight(self, now: float) -> Sight:
        fresh = self._msg_s is not None and now - self._msg_s <= self.cfg.target_timeout_s
        held = now - self._distance_s <= max(self.cfg.hold_distance_s, self.cfg.lost_coast_s)
        distance, aim, last_seen, last_seen_m = (self._distance if held else math.nan), self._angle, self._angle, math.nan
        pose, trail = self.poses.latest, self.trail
        if pose is not None and trail.last is not None:
            trail.prune(pose)
            point = trail.aim(pose, self.cfg.lookahead_m)
            aim = pose.bearing(*point)
            last_seen = pose.bearing(*trail.last)
            last_seen_m = trail.length_from(pose)
            if held:
                distance = last_seen_m
        speed = self.motion.speed(now) if held else 0.0
        to = self._walking_to()
        to_rad, to_m = (pose.bearing(*to), pose.distance(*to)) if pose is not None and to is not None \
            else (math.nan, math.nan)
        seen = fresh and self._seen_now
        coasting = not seen and pose is not None and self._walking_on(now) is not None
        if coasting:
            # Hidden while walking (someone passing in front): follow where its walk leads, at its pace, so the
            # robot keeps its distance instead of stopping and falling behind.
            (px, py), speed = self._walking_on(now)
            distance = last_seen_m + math.dist((px, py), trail.last)  # along the trail, then on
            if last_seen_m <= self.cfg.lookahead_m:
                aim = pose.bearing(px, py)
        walked = self.motion.walked()
        walked_speed = math.hypot(*walked[1]) if walked is not None else 0.0
        walking = walked_speed >= WALKING_MIN_SPEED
        closed, turned_to = False, math.nan
        if not seen and pose is not None and self.free.fresh(now):
            closed = to is not None and self.free.way_closed(pose, *to)
            on_to = self.free.walked_on_to(*walked, now - self.motion.last_s) if walking and walked else None
            turned_to = pose.bearing(*on_to) if on_to is not None else math.nan
        return Sight(now, fresh, self._selected, seen, now - self._seen_s, distance, aim,
                     last_seen, last_seen_m, speed, self._angle, to_rad, to_m, coasting,
                     walked_speed if walking else 0.0, closed, turned_to)

    def _walking_on(self, now: float) -> tuple[tuple[float, float], float] | None:
        """Where the target's walk has led it by ``now`` and its speed, while it has been out of sight for at most
        ``coast_walking_s`` (None: it stood, is not known, or longer)."""
        walked, last_s = self.motion.walked(), self.motion.last_s
        if walked is None or self.trail.last is None or not 0.0 < now - last_s <= self.cfg.coast_walking_s:
            return None
        (x, y), (vx, vy) = walked
        v = math.hypot(vx, vy)
        if v < WALKING_MIN_SPEED:
            return None
        dt = now - last_s
        return (x + vx * dt, y + vy * dt), v

    def _walking_to(self) -> tuple[float, float] | None:
        """The point (odometry frame) the target was walking toward when last seen (None if it stood)."""
        walked = self.motion.walked()
        if walked is None:
            return None
        (x, y), (vx, vy) = walked
        if math.hypot(vx, vy) < WALKING_MIN_SPEED:
            return None
        return x + vx * WALKING_ON_S, y + vy * WALKING_ON_S

    def _step(self, now: float) -> Any:
        s = self.sight(now)
        self.state = self.state.update(self.cfg, s)
        want_v, want_w = self.state.command(self.cfg, s)
        dt = 0.0 if self._sent_s is None else min(max(now - self._sent_s, 0.0), MAX_RAMP_DT_S)
        c, (v, w) = self.cfg, self.command
        if isinstance(self.state, Idle):
            self.command = (0.0, 0.0)  # a plain stop (the robot's safety layer limits the deceleration)
        else:
            self.command = (ramp(v, want_v, c.accel_linear * dt, c.decel_linear * dt),
                            ramp(w, want_w, c.accel_angular * dt, c.accel_angular * dt))
            self.commands += 1
        self._sent_s = now
        return m.twist(*self.command)

    def status(self) -> Any:
        v, w = self.command
        return m.diagnostic_status("control", WARN if self.state.name == "searching" else OK,
                                   f"{self.state.name}: {v:.2f} m/s, {w:.2f} rad/s",
                                   {"state": self.state.name, "vx": v, "wz": w, "commands": self.commands,
                                    "distance_m": self._distance, "estimated_distances": self.estimated,
                                    "outlier_sightings": self.outliers,
                                    "bad_scans": self.free.bad_scans})
