"""The 2-D floor plan: walls as segments with a material, lit zones, and ray casting.

Walls are vertical and go from floor to ceiling, so a 2-D plan is enough for the camera
(one ray per image column), the LiDAR (one ray per beam) and collisions. Door openings
are gaps between segments. The default plan is the paper's Fig. 9: a lab, a door, a right
turn into a 2.2 m wide corridor with glass at both ends, and rooms off the corridor that
people come out of and go into.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numba import njit

from common.errors import ConfigError


class Material(IntEnum):
    """What a wall segment is made of; decides its color, depth validity and LiDAR return."""

    WALL = 0
    LAB_WALL = 1
    DOOR = 2
    FRAME = 3
    GLASS = 4


@dataclass(frozen=True)
class Zone:
    """An axis-aligned rectangle of the plan with its own ambient light level."""

    name: str
    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (x >= self.x0) & (x <= self.x1) & (y >= self.y0) & (y <= self.y1)


@dataclass(frozen=True)
class FloorPlan:
    """Wall segments (S, 4) as x0, y0, x1, y1 with a material each, zones, and the sunlit glass."""

    name: str
    segments: np.ndarray
    materials: np.ndarray
    zones: tuple[Zone, ...]
    ceiling_m: float = 2.7
    # The glass the sun comes through: a line x = sun_x facing -x (into the corridor zone).
    sun_zone: str = "corridor"
    sun_x: float = 31.5

    def zone_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into ``zones`` of each point, -1 outside every zone (door passages)."""
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        out = np.full(np.broadcast(x, y).shape, -1, dtype=np.int8)
        for i, z in enumerate(self.zones):
            out[z.contains(x, y) & (out < 0)] = i
        return out

    def wall_distance(self, x: float, y: float) -> float:
        """Distance from a point to the nearest wall segment (m)."""
        return float(point_segment_distance(np.array([x, y]), self.segments).min())

    def crossing(self, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float] | None:
        """Where the straight walk from a to b first crosses a wall, or None."""
        d = np.array([b[0] - a[0], b[1] - a[1]])
        t, _, _ = ray_segments(np.array(a, dtype=np.float64), d[None, :], self.segments)
        if t[0] <= 1.0:
            return (a[0] + t[0] * d[0], a[1] + t[0] * d[1])
        return None


def ray_segments(origin: np.ndarray, dirs: np.ndarray, segs: np.ndarray,
                 usable: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First hit of rays ``origin + t·dirs`` (dirs (N, 2), any length) on segments (S, 4).

    Returns (t, segment index, position along the segment in m) per ray; t = inf and index
    -1 where nothing is hit. ``usable`` (N, S) bool can hide segments from some rays
    (glass that a LiDAR beam passes through). One compiled pass (:func:`_first_hits`).
    """
    n = len(dirs)
    t, idx, along = np.empty(n), np.empty(n, dtype=np.int64), np.empty(n)
    _first_hits(np.ascontiguousarray(origin, dtype=np.float64), np.ascontiguousarray(dirs, dtype=np.float64),
                np.ascontiguousarray(segs, dtype=np.float64),
                _ALL_USABLE if usable is None else np.ascontiguousarray(usable, dtype=np.bool_), t, idx, along)
    return t, idx, along


_ALL_USABLE = np.zeros((0, 0), dtype=np.bool_)


@njit(cache=True, error_model="numpy")
def _first_hits(origin: np.ndarray, dirs: np.ndarray, segs: np.ndarray, usable: np.ndarray, t_out: np.ndarray,
                idx_out: np.ndarray, along_out: np.ndarray) -> None:
    """Per ray the nearest segment it crosses: the float64 operations of the (N, S) numpy expressions this
    replaced, in their order (cross products, the two quotients, the tests), the first of equal nearest, so
    the same numbers to the bit; ``usable`` empty: every segment."""
    masked = usable.shape[0] > 0
    o0, o1 = origin[0], origin[1]
    for i in range(dirs.shape[0]):
        dx, dy = dirs[i, 0], dirs[i, 1]
        best, k, best_s = np.inf, 0, 0.0
        for j in range(segs.shape[0]):
            p0, p1 = segs[j, 0], segs[j, 1]
            e0, e1 = segs[j, 2] - p0, segs[j, 3] - p1
            denom = dx * e1 - dy * e0
            w0, w1 = p0 - o0, p1 - o1
            t = (w0 * e1 - w1 * e0) / denom
            s = (w0 * dy - w1 * dx) / denom
            ok = (np.abs(denom) > 1e-12) and (t > 1e-9) and (s >= 0.0) and (s <= 1.0)
            if masked:
                ok = ok and usable[i, j]
            if ok and t < best:
                best, k, best_s = t, j, s
        t_out[i] = best
        if np.isfinite(best):
            idx_out[i] = k
            along_out[i] = best_s * np.hypot(segs[k, 2] - segs[k, 0], segs[k, 3] - segs[k, 1])
        else:
            idx_out[i] = -1
            along_out[i] = 0.0


def point_segment_distance(point: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Distance from one point (2,) to each segment (S, 4)."""
    p = segs[:, :2]
    e = segs[:, 2:] - p
    ll = np.maximum((e * e).sum(axis=1), 1e-12)
    u = np.clip(((point - p) * e).sum(axis=1) / ll, 0.0, 1.0)
    c = p + u[:, None] * e
    return np.hypot(point[0] - c[:, 0], point[1] - c[:, 1])


class _PlanBuilder:
    """Collects walls; a wall with doors becomes segments of wall, door and gaps."""

    def __init__(self) -> None:
        self.segs: list[tuple[float, float, float, float]] = []
        self.mats: list[int] = []

    def wall(self, a: tuple[float, float], b: tuple[float, float], mat: Material = Material.WALL) -> None:
        self.segs.append((a[0], a[1], b[0], b[1]))
        self.mats.append(int(mat))

    def horizontal(self, y: float, x0: float, x1: float, *, gaps: tuple[tuple[float, float], ...] = (),
                   doors: tuple[tuple[float, float], ...] = (), mat: Material = Material.WALL) -> None:
        """A wall along x at height y with open gaps and closed doors (each (x_from, x_to))."""
        cuts = sorted([(g0, g1, None) for g0, g1 in gaps] + [(d0, d1, Material.DOOR) for d0, d1 in doors])
        x = x0
        for c0, c1, kind in cuts:
            if c0 > x:
                self.wall((x, y), (c0, y), mat)
            if kind is not None:
                self.wall((c0, y), (c1, y), kind)
            x = c1
        if x < x1:
            self.wall((x, y), (x1, y), mat)

    def jambs(self, x0: float, x1: float, y0: float, y1: float) -> None:
        """The two sides of a doorway through a wall of thickness y1 - y0."""
        self.wall((x0, y0), (x0, y1), Material.FRAME)
        self.wall((x1, y0), (x1, y1), Material.FRAME)

    def room(self, x0: float, y0: float, x1: float, y1: float, *, door_side: str, door: tuple[float, float],
             mat: Material = Material.WALL) -> None:
        """A closed rectangular room with one doorway on its 'south' or 'north' side."""
        south_gaps = (door,) if door_side == "south" else ()
        north_gaps = (door,) if door_side == "north" else ()
        self.horizontal(y0, x0, x1, gaps=south_gaps, mat=mat)
        self.horizontal(y1, x0, x1, gaps=north_gaps, mat=mat)
        self.wall((x0, y0), (x0, y1), mat)
        self.wall((x1, y0), (x1, y1), mat)

    def build(self, name: str, zones: tuple[Zone, ...], **kw: float | str) -> FloorPlan:
        return FloorPlan(name, np.array(self.segs, dtype=np.float64), np.array(self.mats, dtype=np.int8),
                         zones, **kw)  # type: ignore[arg-type]


def paper_fig9() -> FloorPlan:
    """The paper's Fig. 9: lab (7 x 6 m), door, right turn, corridor y 6.2..8.4 from x -3 to 31.5.

    The lab's door is at x 5.2..6.2 in its north wall (y = 6); walking out of it and turning
    right leads east down the corridor to the glass at x = 31.5, where the sun comes in.
    Room N1 (door x 13..14) and N2 (door x 21.5..22.5) open on the left, S1 (door
    x 14.6..15.6) on the right, for people crossing and passing by.
    """
    b = _PlanBuilder()
    # The lab.
    b.room(0.0, 0.0, 7.0, 6.0, door_side="north", door=(5.2, 6.2), mat=Material.LAB_WALL)
    b.jambs(5.2, 6.2, 6.0, 6.2)
    # The corridor's two long walls, with doorways and closed doors.
    b.horizontal(6.2, -3.0, 31.5, gaps=((5.2, 6.2), (14.6, 15.6)), doors=((9.0, 10.0), (20.0, 21.0), (25.5, 26.5)))
    b.horizontal(8.4, -3.0, 31.5, gaps=((13.0, 14.0), (21.5, 22.5)),
                 doors=((2.5, 3.5), (8.0, 9.0), (17.0, 18.0), (26.5, 27.5)))
    # Glass at both ends.
    b.wall((31.5, 6.2), (31.5, 8.4), Material.GLASS)
    b.wall((-3.0, 6.2), (-3.0, 8.4), Material.GLASS)
    # Rooms off the corridor.
    b.room(11.0, 8.6, 16.0, 12.0, door_side="south", door=(13.0, 14.0))
    b.jambs(13.0, 14.0, 8.4, 8.6)
    b.room(20.0, 8.6, 25.0, 12.0, door_side="south", door=(21.5, 22.5))
    b.jambs(21.5, 22.5, 8.4, 8.6)
    b.room(13.0, 2.0, 18.0, 6.0, door_side="north", door=(14.6, 15.6))
    b.jambs(14.6, 15.6, 6.0, 6.2)
    zones = (Zone("lab", 0.0, 0.0, 7.0, 6.0), Zone("corridor", -3.0, 6.2, 31.5, 8.4),
             Zone("room_n1", 11.0, 8.6, 16.0, 12.0), Zone("room_n2", 20.0, 8.6, 25.0, 12.0),
             Zone("room_s1", 13.0, 2.0, 18.0, 6.0))
    return b.build("paper_fig9", zones, sun_zone="corridor", sun_x=31.5)


MAPS = {"paper_fig9": paper_fig9}


def floor_plan(name: str, *, source: str = "scenario") -> FloorPlan:
    """The built-in floor plan called ``name``."""
    if name not in MAPS:
        raise ConfigError(source, "map", f'= "{name}": unknown map; known: {", ".join(sorted(MAPS))}')
    return MAPS[name]()
