"""The simulated world waits for the workstation (``sim.pace_lag_s``): a lower real-time factor under load.

On a loaded machine the workstation judges frames late; the world on the wall clock walks on meanwhile,
so the follower sees less of it per world second than an idle one would (and the target gets away for
the host's sake, not the robot's). Paced, the world runs at real time while the newest frame the
workstation has judged (the stamp of its latest ``target`` message) is at most ``pace_lag_s`` behind
the world's present, and at :data:`BEHIND_RATE` of real time while it is further behind, or while the first
verdict is still to come (``first_verdict_s``: a workstation warming up judges its first frames seconds late). It never stops
outright: a frame lost on the way is never judged, and the next one must still come.

Paced, the world's clock stamps everything the simulated robot publishes (images, truth, odometry, scans),
so the workstation, whose controller reads the stamps (common/clock.py), sees a consistent, slower world.
With nobody judging it runs at real time: no ``target`` message for :data:`QUIET_S` (no perception), or the
workstation's link lost (the robot process calls :meth:`ConsumerPace.forget`) — an outage is the world's time.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Callable

from common import messages as m
from common.status import OK

BEHIND_RATE = 0.1  # world seconds per wall second while the workstation is behind (never 0: see the docstring)
QUIET_S = 2.0      # no judged frame for this long (wall): nobody is judging, the world runs at real time


class WorldClock:
    """Stamps from the world's own time: the wall clock when the world started plus its simulated seconds."""

    def __init__(self, world_time_s: Callable[[], float], *, wall_ns: Callable[[], int] = m.now_ns) -> None:
        self._world_time_s = world_time_s
        self._wall_ns = wall_ns
        self._epoch_ns: int | None = None  # fixed at the first stamp (the base loop's start: the world's)
        self._lock = threading.Lock()

    def __call__(self) -> int:
        with self._lock:
            if self._epoch_ns is None:
                self._epoch_ns = self._wall_ns() - round(self._world_time_s() * 1e9)
        return self._epoch_ns + round(self._world_time_s() * 1e9)


class ConsumerPace:
    """How fast the world may run: 1 while the workstation keeps up, :data:`BEHIND_RATE` while it is behind."""

    def __init__(self, lag_s: float, clock: WorldClock, *, first_verdict_s: float = QUIET_S,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        """``first_verdict_s``: from the first step, the world waits this long (wall) for the first verdict (a
        workstation warming up, its first frames judged seconds late); then, still with none, it runs at real time."""
        self.lag_ns = round(lag_s * 1e9)
        self._clock = clock
        self._monotonic = monotonic
        self._judged_ns: int | None = None
        self._heard_s = -float("inf")
        self._first_verdict_s = first_verdict_s
        self._started_s: float | None = None
        self.behind_ticks = 0  # base ticks the world ran slowed (status)
        self.ticks = 0

    def on_judged(self, stamp_ns: int) -> None:
        """The workstation judged the frame stamped ``stamp_ns`` (a ``target`` message)."""
        self._judged_ns = stamp_ns if self._judged_ns is None else max(self._judged_ns, stamp_ns)
        self._heard_s = self._monotonic()

    def forget(self) -> None:
        """The workstation's link is lost: nobody is judging (real time) until a verdict comes again."""
        self._judged_ns = None

    def rate(self) -> float:
        """World seconds per wall second for the next step."""
        self.ticks += 1
        now = self._monotonic()
        if self._started_s is None:
            self._started_s = now
        if self._judged_ns is None and self._heard_s == -float("inf") and now - self._started_s < self._first_verdict_s:
            self.behind_ticks += 1
            return BEHIND_RATE  # the first verdict is still to come
        if self._judged_ns is None or now - self._heard_s > QUIET_S:
            return 1.0
        if self._clock() - self._judged_ns <= self.lag_ns:
            return 1.0
        self.behind_ticks += 1
        return BEHIND_RATE

    def status(self) -> Any:
        share = self.behind_ticks / self.ticks if self.ticks else 0.0
        return m.diagnostic_status("robot/sim_pace", OK, f"world slowed on {100 * share:.0f} % of base ticks",
                                   {"lag_s": self.lag_ns / 1e9, "ticks": self.ticks, "behind_ticks": self.behind_ticks})
