"""Configuration of placement and of the workstation's stream handling."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from common.config.loader import setting

Host = Literal["robot", "workstation"]


@dataclass(frozen=True)
class PlacementSection:
    """Which process runs each placeable stage."""

    perception: Host = setting("workstation", doc="Process that runs detect → track → features → identify")
    control: Host = setting("workstation", doc="Process that runs the follow controller")

    def on(self, host: str) -> list[str]:
        """The stages placed on ``host`` ("robot" or "workstation"), in pipeline order."""
        return [name for name in PLACEABLE if getattr(self, name) == host]


PLACEABLE = ("perception", "control")  # the stages [placement] places, in pipeline order


@dataclass(frozen=True)
class StreamsSection:
    """How received camera streams are paired and reported."""

    pair_tolerance_s: float = setting(0.002, ge=0.0, le=1.0, unit="s",
                                      doc="Color and depth whose stamps differ by at most this are a pair")
    pair_window: int = setting(8, ge=1, le=256, doc="Unpaired frames kept per stream while waiting for the other")
    report_period_s: float = setting(5.0, gt=0.0, le=3600.0, unit="s", doc="Log stream statistics this often")


@dataclass(frozen=True)
class StatusSection:
    """Diagnostics every process publishes on `status`."""

    period_s: float = setting(1.0, gt=0.0, le=60.0, unit="s", doc="Status publishing period")
    bad_input_log_period_s: float = setting(5.0, gt=0.0, le=3600.0, unit="s",
                                            doc="At most one log line per source of bad input per this period")
