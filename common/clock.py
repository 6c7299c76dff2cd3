"""Clocks read from message stamps: the robot's time as its messages tell it.

A stage that judges time from when messages *arrive* sees a loaded host's delays as the world's:
frames that come 0.2 s late and unevenly make a walking person look faster or slower, and a world
slowed down to what the host keeps up with looks frozen to a
wall-clock timer. Judged by the stamps the robot put on its frames and odometry, neither happens.
"""

from __future__ import annotations

RESTART_S = 10.0  # a stamp this much older than the newest: the robot's clock started over (a new run, a replay loop)


class StampTime:
    """The newest ``header.stamp`` seen (ns); never goes back, except when the stamps start over."""

    def __init__(self, *, restart_s: float = RESTART_S) -> None:
        self.now_ns: int | None = None
        self._restart_ns = int(restart_s * 1e9)

    def advance(self, stamp_ns: int) -> bool:
        """Take one message's stamp; True when it starts the clock over (older than the newest by ``restart_s``).

        A merely late message (a frame judged after newer odometry came) leaves the clock where it is."""
        if self.now_ns is not None and stamp_ns < self.now_ns - self._restart_ns:
            self.now_ns = stamp_ns
            return True
        self.now_ns = stamp_ns if self.now_ns is None else max(self.now_ns, stamp_ns)
        return False
