"""The simulated world: scenario, people, robot, camera, LiDAR — and its one clock.

World time moves in exactly one place, :meth:`SimWorld.advance` (the robot's kinematics
step). In ``heeler robot`` the sim base's ``update(dt)``, called by the base loop, calls it;
in the lockstep runner the same base loop tick calls it on the simulated clock. Camera
frames and LiDAR scans only *read* the world at its current time, so however often they
are taken, they never move it.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from common import messages as m
from common.config import HeelerConfig
from common.status import OK, WARN
from robot_side.sim.lidar import LidarCaster
from robot_side.sim.lighting import LightField
from robot_side.sim.people import PersonLook, PersonState, Walk, leg_circles, person_state
from robot_side.sim.render import Rendered, Renderer
from robot_side.sim.robot import RobotBody
from robot_side.sim.scenario import Scenario, load_scenario
from robot_side.sim.truth import truth_message


@dataclass
class SimFrame:
    """One camera frame of the simulation with its ground truth."""

    frame: int
    time_s: float
    stamp_ns: int
    color: np.ndarray | None  # None when not rendered (SimWorld.render(color=False))
    depth_mm: np.ndarray | None
    ids: np.ndarray
    truth: Any  # heeler_msgs/SimTruth
    rendered: Rendered


class SimWorld:
    """Everything simulated, for one scenario and seed."""

    def __init__(self, scenario: Scenario, cfg: HeelerConfig) -> None:
        self.scenario, self.cfg = scenario, cfg
        spec, sim = scenario.spec, cfg.sim
        self.looks = [PersonLook.of(p) for p in scenario.people]
        self.walks = [Walk(p) for p in scenario.people]
        self.names = [p.name for p in scenario.people]
        self.light = LightField(scenario.plan, spec.lighting.levels())
        self.renderer = Renderer(scenario.plan, self.light, cfg.camera, spec.sensors, noise=sim.noise,
                                 seed=scenario.seed, background_scale=sim.background_scale)
        self.lidar = LidarCaster(scenario.plan, sim, spec.sensors, noise=sim.noise, seed=scenario.seed)
        r = spec.robot
        self.robot = RobotBody(cfg.base, scenario.plan, x=r.x, y=r.y, yaw=math.radians(r.yaw_deg),
                               radius_m=sim.robot_radius_m)
        self.on_truth: Any = None  # called with each rendered frame's SimTruth (the robot publishes it)
        self.time_s = 0.0
        self.frames = 0
        self.scans = 0
        self.render_wall_s = 0.0  # wall time inside the renderer (benchmarks split it from the rest)
        self._states: tuple[float, list[PersonState]] = (math.nan, [])  # the last time asked for, and its states
        self._lock = threading.RLock()

    @classmethod
    def from_config(cls, cfg: HeelerConfig, *, scenario: str | None = None, seed: int | None = None) -> "SimWorld":
        """The world of ``[sim]`` (scenario and seed overridable)."""
        if seed is None and cfg.sim.seed >= 0:
            seed = cfg.sim.seed
        return cls(load_scenario(scenario or cfg.sim.scenario, seed=seed), cfg)

    # -- the clock ----------------------------------------------------------------------------
    def advance(self, dt: float) -> None:
        """Move time on by dt seconds: the robot drives, people walk (they are functions of time)."""
        with self._lock:
            t = self.time_s + dt
            xy = np.array([[s.x, s.y] for s in self.states(t)]).reshape(-1, 2)
            self.robot.step(dt, t, xy, self.names)
            self.time_s = t

    @property
    def done(self) -> bool:
        """The scenario's duration has passed."""
        return self.time_s >= self.scenario.spec.duration_s

    # -- reading the world -----------------------------------------------------------------
    def states(self, t: float | None = None) -> list[PersonState]:
        """Everyone at time t (default now). People are functions of time: the states of the time last
        asked for are kept, so the frames and scans at a tick's time reuse the tick's."""
        t = self.time_s if t is None else t
        cached_t, states = self._states
        if t != cached_t:
            states = [person_state(w, look, t) for w, look in zip(self.walks, self.looks)]
            self._states = (t, states)
        return list(states)

    def pose(self) -> tuple[float, float, float]:
        with self._lock:
            return (self.robot.x, self.robot.y, self.robot.yaw)

    def _snapshot(self) -> tuple[float, tuple[float, float, float], list[PersonState]]:
        with self._lock:
            return self.time_s, (self.robot.x, self.robot.y, self.robot.yaw), self.states()

    def render(self, stamp_ns: int, *, color: bool = True, depth: bool = True,
               color_regions: Sequence[tuple[int, int, int, int]] | None = None,
               depth_regions: Sequence[tuple[int, int, int, int]] | None = None) -> SimFrame:
        """Render the camera at the current time; its truth carries the same stamp. ``color``/``depth`` False leave
        that image out (None); ``color_regions``/``depth_regions`` render it only in those boxes (see
        Renderer.render)."""
        t, pose, states = self._snapshot()
        self.frames += 1
        t0 = time.perf_counter()
        out = self.renderer.render(pose, self.looks, states, self.frames, color=color, depth=depth,
                                   color_regions=color_regions, depth_regions=depth_regions)
        self.render_wall_s += time.perf_counter() - t0
        truth = truth_message(self, out, states, pose, t, stamp_ns, self.frames)
        return SimFrame(self.frames, t, stamp_ns, out.color, out.depth_mm, out.ids, truth, out)

    def scan(self, stamp_ns: int) -> Any:
        """One LiDAR revolution at the current time, as a LaserScan."""
        _, pose, states = self._snapshot()
        legs, radii = leg_circles(self.looks, states, self.cfg.sim.lidar_height_m)
        self.scans += 1
        return self.lidar.message(self.lidar.ranges(pose, legs, radii, self.scans), stamp_ns)

    def status(self) -> Any:
        r = self.robot
        last = r.collisions[-1].what if r.collisions else ""
        return m.diagnostic_status(
            "robot/sim", WARN if r.collisions else OK,
            f"{self.scenario.name} seed {self.scenario.seed}: t = {self.time_s:.1f} s"
            + (f", {len(r.collisions)} collision(s), last with {last}" if r.collisions else ""),
            {"time_s": self.time_s, "frames": self.frames, "scans": self.scans, "collisions": len(r.collisions),
             "x": r.x, "y": r.y, "yaw": r.yaw})
