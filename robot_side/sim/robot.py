"""The simulated robot's body: differential-drive kinematics in the world, and collisions.

It uses the same speed/acceleration limits and exact-arc integration as the kinematic base
(:mod:`robot_side.base.kinematic`), but lives in world coordinates and has a footprint: a
move that would bring the footprint into a wall or a person is refused (the robot stops
where it was) and reported once per contact.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from common.config.robot import BaseSection
from common.ramps import approach
from robot_side.base import OdomState
from robot_side.base.kinematic import VelocityRamp, integrate_pose
from robot_side.sim.floorplan import FloorPlan, point_segment_distance
from robot_side.sim.people import BODY_RADIUS_M

log = logging.getLogger(__name__)
CONTACT_RELEASE_M = 0.05  # one contact lasts until the footprint is this far clear again


@dataclass(frozen=True)
class Collision:
    """One contact: when, and with what ("wall" or "person:<name>")."""

    time_s: float
    what: str
    x: float
    y: float


class RobotBody:
    """Pose, velocity, odometer and contacts of the robot in the world."""

    def __init__(self, cfg: BaseSection, plan: FloorPlan, *, x: float, y: float, yaw: float,
                 radius_m: float = 0.25) -> None:
        self._plan, self.radius_m = plan, radius_m
        self.start = (x, y, yaw)
        self.x, self.y, self.yaw = x, y, yaw
        self.vx = self.wz = 0.0
        self._ramp = VelocityRamp(cfg)
        self.travelled_m = 0.0
        self.collisions: list[Collision] = []
        self._touching: set[str] = set()

    def drive(self, vx: float, wz: float) -> None:
        self._ramp.drive(vx, wz)

    def stop(self) -> None:
        self._ramp.stop()

    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the robot somewhere (scripted rigs, tests); velocity is kept."""
        self.x, self.y, self.yaw = x, y, yaw

    def step(self, dt: float, t: float, people_xy: np.ndarray, names: list[str]) -> None:
        """Advance by dt at time t; refuse a move into a wall or a person (positions (P, 2))."""
        vx, wz = self._ramp.step(self.vx, self.wz, dt)
        x, y, yaw = integrate_pose(self.x, self.y, self.yaw, vx, wz, dt)
        there = self._gaps(x, y, people_xy)  # each distance once per step: the base ticks at 50 Hz
        hits = self._touched(there, names)
        for what in sorted(hits - self._touching):
            self.collisions.append(Collision(t, what, x, y))
            log.warning("sim: robot collided with %s at (%.2f, %.2f), t = %.2f s", what, x, y, t)
        self._touching |= hits
        clearance = self._clear(there)
        here = self._clear(self._gaps(self.x, self.y, people_xy)) if hits else clearance
        if hits and clearance < here:
            self.vx = self.wz = 0.0  # blocked: stays where it was (backing away stays possible)
            clearance = here
        else:
            self.travelled_m += math.hypot(x - self.x, y - self.y)
            self.x, self.y, self.yaw, self.vx, self.wz = x, y, yaw, vx, wz
        if clearance > CONTACT_RELEASE_M:
            self._touching = set()  # clear of everything: a new contact is a new collision

    def contacts(self, x: float, y: float, people_xy: np.ndarray, names: list[str]) -> set[str]:
        """What the footprint at (x, y) touches."""
        return self._touched(self._gaps(x, y, people_xy), names)

    def _gaps(self, x: float, y: float, people_xy: np.ndarray) -> tuple[float, np.ndarray]:
        """Distance from (x, y) to the nearest wall, and to each person's centre."""
        wall = float(point_segment_distance(np.array([x, y]), self._plan.segments).min())
        people = np.hypot(people_xy[:, 0] - x, people_xy[:, 1] - y) if len(people_xy) else np.zeros(0)
        return wall, people

    def _touched(self, gaps: tuple[float, np.ndarray], names: list[str]) -> set[str]:
        wall, people = gaps
        hits = {"wall"} if wall < self.radius_m else set()
        hits.update(f"person:{names[i]}" for i in np.flatnonzero(people < self.radius_m + BODY_RADIUS_M))
        return hits

    def _clear(self, gaps: tuple[float, np.ndarray]) -> float:
        """How far the footprint is from touching anything."""
        wall, people = gaps
        d = wall - self.radius_m
        if len(people):
            d = min(d, float(people.min()) - self.radius_m - BODY_RADIUS_M)
        return float(d)

    def odom(self) -> OdomState:
        """Odometry: the pose relative to the start pose, as wheel odometry reports it."""
        x0, y0, yaw0 = self.start
        dx, dy = self.x - x0, self.y - y0
        c, s = math.cos(-yaw0), math.sin(-yaw0)
        yaw = math.atan2(math.sin(self.yaw - yaw0), math.cos(self.yaw - yaw0))
        return OdomState(c * dx - s * dy, s * dx + c * dy, yaw, self.vx, self.wz)
