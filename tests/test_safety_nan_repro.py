"""The NaN cmd_vel repro of issue 15, on the simulated base through the real safety layer and base loop.

Held by the LiDAR stop zone about half a metre from the lab's east wall, the robot is sent −NaN (and the
other non-finite commands) at 20 Hz. Before the fix −NaN turned the stop zone round (``copysign``), the
ramps passed it on and the base's clamp made it +max_linear: 0.97 m/s into the wall, a collision, and no
limit in the status. Now it must stay at 0, where it was, with the refusals counted.
"""

from __future__ import annotations

import math

import pytest
from sim_util import scenario_dict, standing, world_of

from common import messages as m
from robot_side.base.loop import BaseLoop
from robot_side.devices import lidar_mount
from robot_side.safety.layer import SafetyLayer
from robot_side.sim.devices import SimBase

BASE_HZ, SCAN_HZ, CMD_HZ = 50, 10, 20
NEG_NAN = math.copysign(math.nan, -1.0)


class _Rig:
    """The robot's base loop on a simulated clock: ticks at 50 Hz, scans at 10 Hz, cmd_vel at 20 Hz."""

    def __init__(self) -> None:
        data = scenario_dict([standing("A", 25.0, 7.3)], robot=(4.5, 3.0, 0.0))  # facing the lab's east wall x = 7
        self.world = world_of(data, "sim.noise=false", "base.kind=sim", "lidar.kind=sim")
        cfg = self.world.cfg
        self.safety = SafetyLayer(cfg.safety, lidar_mount=lidar_mount(cfg.lidar))
        self.loop = BaseLoop(None, SimBase(self.world), self.safety, cfg.base)  # type: ignore[arg-type]  # tick() only
        self.tick = 0
        self.speeds: list[tuple[float, float]] = []

    @property
    def t(self) -> float:
        return self.tick / BASE_HZ

    def run(self, seconds: float, cmd: tuple[float, float], *, until=None) -> None:
        end = self.tick + round(seconds * BASE_HZ)
        while self.tick < end and not (until and until()):
            self.tick += 1
            if self.tick % (BASE_HZ // SCAN_HZ) == 0:
                self.safety.on_scan(self.world.scan(int(self.t * 1e9)), self.t)
            if self.tick * CMD_HZ // BASE_HZ > (self.tick - 1) * CMD_HZ // BASE_HZ:  # 20 times a second
                self.safety.on_cmd_vel(*cmd, self.t)
            s = self.loop.tick(self.t, 1.0 / BASE_HZ)
            self.speeds.append((s.vx, s.wz))


@pytest.mark.parametrize("cmd", [(NEG_NAN, 0.0), (math.nan, 0.0), (0.0, math.nan), (math.inf, 0.0), (-math.inf, 0.0),
                                 (NEG_NAN, NEG_NAN)], ids=["-nan", "nan", "wz-nan", "inf", "-inf", "both--nan"])
def test_held_by_the_stop_zone_a_non_finite_cmd_vel_at_20_hz_leaves_the_base_at_zero(cmd):
    rig = _Rig()
    robot = rig.world.robot
    held = lambda: "lidar stop zone" in (rig.safety.last_decision.reason or "") and robot.vx == 0.0  # noqa: E731
    rig.run(12.0, (0.5, 0.0), until=held)
    assert held(), "the stop zone never held the robot before the wall"
    clearance = rig.safety.last_zone.clearance_m
    assert 0.3 < clearance <= rig.world.cfg.safety.stop_zone_m
    x, y, yaw = robot.x, robot.y, robot.yaw
    rig.speeds.clear()
    rig.run(3.0, cmd)
    assert rig.speeds and all(s == (0.0, 0.0) for s in rig.speeds), max(rig.speeds, key=lambda s: abs(s[0]) + abs(s[1]))
    assert (robot.x, robot.y, robot.yaw) == (x, y, yaw)
    assert robot.collisions == []
    values = m.status_values(rig.safety.status())
    assert values["refused:cmd_vel"] == str(3 * CMD_HZ)
    assert "non-finite refused" in values["stop_reason"]
    print(f"{cmd}: held {clearance:.2f} m from the wall, 60 refused, moved 0 m; status: {values['stop_reason']}")
