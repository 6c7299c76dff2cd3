"""The colours people are drawn in, the same on the page (static/app.js) and in ``heeler track --out`` videos:
the target green, the target's last known box yellow, everyone else red (the paper's Figs. 2 and 15)."""

from __future__ import annotations

TARGET = "#2ecc40"
LAST = "#ffdc00"
OTHER = "#ff4136"
OVERLAY = {"target": TARGET, "last": LAST, "other": OTHER}


def bgr(hex_colour: str) -> tuple[int, int, int]:
    """``#rrggbb`` as OpenCV's (blue, green, red)."""
    h = hex_colour.lstrip("#")
    r, g, b = (int(h[i:i + 2], 16) for i in (0, 2, 4))
    return b, g, r
