"""Configuration of the browser UI (``heeler ui``, ``heeler workstation --ui``): [ui]."""

from __future__ import annotations

from dataclasses import dataclass

from common.config.loader import setting


@dataclass(frozen=True)
class UiSection:
    """Where the target-selection page is served and how much of the robot's streams it forwards."""

    host: str = setting("127.0.0.1", doc="Address the page is served on (0.0.0.0: every interface; the page "
                                         "can e-stop and select, so open it only on a trusted network)")
    port: int = setting(8080, ge=0, le=65535, doc="TCP port of the page (0: any free port, logged at start)")
    max_fps: float = setting(30.0, gt=0.0, le=120.0, unit="Hz", doc="At most this many color frames per second "
                                                                   "to each browser")
    depth_fps: float = setting(10.0, ge=0.0, le=60.0, unit="Hz", doc="At most this many depth views per second "
                                                                    "(each is decoded and colour-mapped once; 0: off)")
    credit: int = setting(2, ge=1, le=16, doc="Frames of one stream in flight to a browser before it acknowledges "
                                              "one (bounds the latency on a slow link: older frames are skipped)")
    jpeg_passthrough: bool = setting(True, doc="Forward the robot's JPEG bytes untouched (off: decode, scale "
                                               "and re-encode, for a slow link to a third computer)")
    reencode_scale: float = setting(1.0, ge=0.1, le=1.0, doc="Without passthrough: scale of the forwarded color "
                                                             "image (clicks and boxes stay in camera pixels)")
    reencode_quality: int = setting(70, ge=10, le=100, doc="JPEG quality of re-encoded color and of the depth view")
    depth_max_m: float = setting(6.0, gt=0.0, le=100.0, unit="m", doc="Depth at the far end of the colour map")
    stats_period_s: float = setting(1.0, gt=0.0, le=60.0, unit="s", doc="Send stream statistics this often")
    stale_s: float = setting(3.0, gt=0.0, le=3600.0, unit="s", doc="A status or target older than this is "
                                                                   "shown as stale")
    read_only: bool = setting(False, doc="Watch only: refuse select, e-stop and resume (a monitor on a "
                                         "third computer)")
