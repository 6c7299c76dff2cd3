"""The follow controller's states, one small class each; ``update()`` returns the next state.

idle ⇄ following → searching → following | idle. A state also says what to command:
``command()`` gives the wanted (forward speed, turn rate) before limits and ramps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from common.config.follow import ControlSection

WALKED_ON_M = 0.3  # lost farther than the following distance plus this along the trail: it walked on out of
                   # sight (through a door): follow its trail at once instead of waiting
SEARCH_REACH_M = 0.5  # searching, the robot drives along the trail until this close to where the target was last seen
PROGRESS_M = 0.1      # ... coming at least this much nearer within search_blocked_s, or the way is blocked


@dataclass(frozen=True)
class Sight:
    """What the controller knows of the target at one instant."""

    now_s: float
    fresh: bool          # perception spoke within target_timeout_s
    selected: bool       # a target is selected (perception is not waiting)
    seen: bool           # the target is in perception's latest frame
    since_seen_s: float  # time since it was last in a frame (inf: never)
    distance_m: float    # distance to keep (along the trail, or forward), NaN when unknown
    aim_rad: float       # where to steer: the trail's aim point or the target, positive to the left (NaN: nowhere)
    last_seen_rad: float  # bearing of where the target was last seen (NaN: never seen)
    last_seen_m: float = math.nan  # distance along the trail to where it was last seen (NaN: unknown)
    target_speed: float = 0.0      # the target's walking speed over the floor (m/s; 0 when unknown)
    left_view_rad: float = math.nan  # its angle in the camera when last seen: the side it left the view on
    walking_to_rad: float = math.nan  # bearing of where it was walking to when last seen (NaN: standing, unknown)
    walking_to_m: float = math.nan    # distance to that point (NaN: standing, unknown)
    coasting: bool = False            # not seen, but followed on where its walk leads (distance and aim are there)
    walked_speed: float = 0.0         # how fast it was walking when last seen (m/s; 0: standing, unknown)
    way_on_closed: bool = False       # the LiDAR shows something inside the robot's stop zone on its way to where
                                      # the target was walking (the safety layer would hold the robot there)
    turned_to_rad: float = math.nan   # its own way closed on the scan: bearing of where it can be by now, walked on
                                      # at its pace along the free heading nearest its own (NaN: open, no scan, standing)


def pursue(cfg: "ControlSection", distance_m: float, aim_rad: float, speed: float = 0.0) -> tuple[float, float]:
    """Keep ``follow_distance_m`` (the target's own ``speed`` fed forward) and turn toward the aim; slower
    forward the more the aim is to the side."""
    a = aim_rad if math.isfinite(aim_rad) else 0.0
    dead = math.radians(cfg.angle_deadband_deg)
    turn = 0.0 if abs(a) <= dead else cfg.angle_gain * (a - math.copysign(dead, a))
    turn = max(-cfg.max_angular, min(cfg.max_angular, turn))
    if not math.isfinite(distance_m):
        return 0.0, turn  # no idea how far: turn toward it, do not drive
    v = cfg.speed_feedforward * speed + cfg.distance_gain * (distance_m - cfg.follow_distance_m)
    v = max(-cfg.max_reverse, min(cfg.max_linear, v))
    v *= max(0.0, 1.0 - abs(a) / math.radians(cfg.slow_turn_deg))
    return v, turn


class State:
    name = "?"

    def update(self, cfg: "ControlSection", s: Sight) -> "State":
        raise NotImplementedError

    def command(self, cfg: "ControlSection", s: Sight) -> tuple[float, float]:
        return 0.0, 0.0


class Idle(State):
    """Nothing to follow (no selection, or perception silent): stand still."""

    name = "idle"

    def update(self, cfg: "ControlSection", s: Sight) -> State:
        if not (s.fresh and s.selected):
            return self
        if s.seen:
            return Following()
        if s.since_seen_s < cfg.search_max_s:
            return Searching(s.now_s - s.since_seen_s)  # perception stalled a moment mid-search: search on
        return self


class Following(State):
    """The target is in view (or was a moment ago): keep the distance, face it."""

    name = "following"

    def update(self, cfg: "ControlSection", s: Sight) -> State:
        if not (s.fresh and s.selected):
            return Idle()
        if s.seen or s.since_seen_s < cfg.lost_coast_s or s.coasting:
            return self
        return Searching(s.now_s - s.since_seen_s)

    def command(self, cfg: "ControlSection", s: Sight) -> tuple[float, float]:
        return pursue(cfg, s.distance_m, s.aim_rad, s.target_speed)


class Searching(State):
    """The target is lost: stop and wait a moment (at once if it was lost farther than the following
    distance: it walked on), drive along its trail to where it was last seen, on toward where it was walking
    (out of a door and round a corner it is hidden by the wall: from the door the robot sees only the wall),
    and turn toward where it was walking (or the way it left the view); without a trail turn toward where it
    was last seen."""

    name = "searching"

    def __init__(self, lost_at_s: float) -> None:
        self.lost_at_s = lost_at_s
        self.turn = 0.0  # the way it turns at the last sighting, chosen once there (+1 left, -1 right)
        self.looked = False  # the turn has been set toward where the target can be (once, when the walk-on ends)
        self.reached = False  # it has been where the target was last seen
        self.along_trail = Progress()  # toward where the target was last seen
        self.walking_on = Progress()   # toward where it was walking
        self.walked_on_until = math.nan  # walking on toward where the target was walking, until then (s)
        self.walked_on = False  # the walk-on is over (reached, timed out, or blocked): it does not start again

    def update(self, cfg: "ControlSection", s: Sight) -> State:
        if not (s.fresh and s.selected):
            return Idle()
        if s.seen:
            return Following()
        if s.now_s - self.lost_at_s >= cfg.search_max_s:
            return Idle()
        return self

    def command(self, cfg: "ControlSection", s: Sight) -> tuple[float, float]:
        if not cfg.search:
            return 0.0, 0.0
        a = s.last_seen_rad
        trail = math.isfinite(s.last_seen_m) and cfg.search_speed > 0
        walked_on = trail and s.last_seen_m > cfg.follow_distance_m + WALKED_ON_M
        if s.now_s - self.lost_at_s < cfg.search_delay_s and not walked_on:
            return 0.0, 0.0  # close by, most likely hidden behind someone passing: wait a moment
        if trail and not self.reached and s.last_seen_m > SEARCH_REACH_M and not self._blocked(cfg, s):
            return _creep(cfg, s.aim_rad, _pace(cfg, s))  # along the trail to where it was last seen
        if trail:
            # There and nothing in view: go on a little toward where it was walking (out of a door and round a
            # corner the wall hides it: from the door the robot sees only the wall), then turn the way it was
            # walking (through a door and round into a corridor it is often lost mid-image, hidden by the wall,
            # not at the side of the view), else the way it left the camera's view, and keep turning that way
            # until it is found or the search times out; never stand. The way is chosen once, on arriving.
            # Where its walk led is behind a wall (out of a door, the corridor's far wall): where the scan shows
            # the way closed the walk-on stops asking to drive there (it stands where it sees round the corner),
            # and the turn after it is toward where the target can be by now (it turned along the wall), not by
            # the sign of a bearing into that wall.
            self.reached = True
            dead = math.radians(cfg.angle_deadband_deg)
            if not self.turn:
                walking = s.walking_to_rad if math.isfinite(s.walking_to_rad) and abs(s.walking_to_rad) > dead \
                    else math.nan
                a = walking if math.isfinite(walking) else s.left_view_rad if math.isfinite(s.left_view_rad) else a
                self.turn = _sign(a)
            aim = self._walking_on(cfg, s)
            if math.isfinite(aim):
                return _creep(cfg, aim, 0.0 if s.way_on_closed else _pace(cfg, s))
            if not self.looked:
                self.looked = True
                if math.isfinite(s.turned_to_rad) and abs(s.turned_to_rad) > dead:
                    self.turn = _sign(s.turned_to_rad)
            return 0.0, self.turn * cfg.search_rate
        if math.isfinite(a) and abs(a) < math.radians(cfg.angle_deadband_deg):
            return 0.0, 0.0  # no trail, facing where it was: nothing to turn to
        return 0.0, _sign(a) * cfg.search_rate

    def _blocked(self, cfg: "ControlSection", s: Sight) -> bool:
        """No way on along the trail: it has come no nearer where the target was last seen for
        ``search_blocked_s`` (a wall, or someone standing there, and the safety layer holding the robot: turn and
        look instead)."""
        return self.along_trail.stalled(s.last_seen_m, s.now_s, cfg.search_blocked_s)

    def _walking_on(self, cfg: "ControlSection", s: Sight) -> float:
        """The bearing of where the target was walking while the walk-on lasts, NaN when it is over (once over, it
        is over): the target was walking, that point is not reached, the time it takes at the search speed (and a
        second more: the safety layer may slow the robot by a wall) has not run out, and the robot came nearer
        within ``search_blocked_s`` (someone standing there, the safety layer holding it). Where the scan shows
        the way closed the robot is held anyway: it is not asked to drive (``command``), the time is kept."""
        if self.walked_on or not (math.isfinite(s.walking_to_m) and s.walking_to_m > SEARCH_REACH_M):
            self.walked_on = True
            return math.nan
        if math.isnan(self.walked_on_until):
            self.walked_on_until = s.now_s + s.walking_to_m / max(_pace(cfg, s), 1e-3) + 1.0
        stalled = not s.way_on_closed and self.walking_on.stalled(s.walking_to_m, s.now_s, cfg.search_blocked_s)
        self.walked_on = s.now_s >= self.walked_on_until or stalled
        return math.nan if self.walked_on else s.walking_to_rad


class Progress:
    """Whether a distance still to go has come down by ``PROGRESS_M`` within a given time."""

    def __init__(self) -> None:
        self.nearest_m, self.since_s = math.inf, math.nan  # how near it got, and when

    def stalled(self, distance_m: float, now_s: float, within_s: float) -> bool:
        if distance_m < self.nearest_m - PROGRESS_M:
            self.nearest_m, self.since_s = distance_m, now_s
        elif math.isnan(self.since_s):
            self.since_s = now_s
        return now_s - self.since_s > within_s


def _sign(a: float) -> float:
    """The way to turn toward bearing ``a``: -1 right, +1 left (also when it is not known)."""
    return -1.0 if math.isfinite(a) and a < 0 else 1.0


def _pace(cfg: "ControlSection", s: Sight) -> float:
    """How fast to search along the trail: the search speed, or the target's own walking pace when it was faster
    (within ``max_linear``; 0 when ``search_speed`` is 0: only turn). The trail is where a person just walked, and
    a walker hidden by a wall walks on: at half its pace the robot fell 5–9 m behind by the time it reached the
    door the target had turned out of, and saw it again, if at all, at the edge of the detector's range."""
    if cfg.search_speed <= 0:
        return 0.0
    return max(cfg.search_speed, min(s.walked_speed, cfg.max_linear))


def _creep(cfg: "ControlSection", aim_rad: float, speed: float) -> tuple[float, float]:
    """Toward ``aim_rad`` at ``speed``, slower the more it is to the side."""
    _v, w = pursue(cfg, math.inf, aim_rad)
    v = speed * max(0.0, 1.0 - abs(aim_rad) / math.radians(cfg.slow_turn_deg))
    return v, max(-cfg.search_rate, min(cfg.search_rate, w))
