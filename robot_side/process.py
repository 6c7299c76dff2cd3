"""The robot process: sources, safety and base, plus the stages placed on the robot."""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable, Sequence

from common import keys
from common import messages as m
from common.camera import Intrinsics
from common.codecs import ImageCodec
from common.acl import grants_by_identity
from common.acl_refusals import AclRefusals
from common.config import HeelerConfig
from common.peers import AccessStatus
from common.ros.frames import RobotFrames, static_transforms
from common.stage import Bus
from common.status import OK, WARN, StatusReporter
from common.transport import SampleInfo, Wire
from robot_side.base.covariance import OdometryCovariance
from robot_side.base.loop import BaseLoop
from robot_side.companion import Companion, companion_command
from robot_side.camera.streamer import CameraStreamer
from robot_side.devices import build_devices, lidar_mount
from robot_side.safety.estop import JoystickEStop
from robot_side.safety.layer import Decision, SafetyLayer
from robot_side.safety.link import LinkGuard

log = logging.getLogger(__name__)

COMPANION_WAIT_S = 20.0  # the robot waits this long at most for its companion (stages placed on the robot)


class RobotProcess:
    """Everything that runs on the robot, wired to one Zenoh session."""

    def __init__(self, cfg: HeelerConfig, *, config_path: str = "config", config_file: str | None = None,
                 overrides: Sequence[str] = ()) -> None:
        """``config_file`` and ``overrides`` are what ``cfg`` was loaded from: a companion process running the
        stages placed on the robot (``[placement]``) is started with them."""
        self.cfg = cfg
        self.devices = build_devices(cfg, config_path=config_path)
        # Access control is applied where the robot listens; count what it refuses (before the session opens)
        enforces = cfg.access_control.enabled and bool(cfg.zenoh.robot.listen)
        self.acl_refusals = AclRefusals().install() if enforces else None
        self.wire = Wire.open(cfg, "robot")
        self.bus = Bus(self.wire)
        lidar = self.devices.lidar
        self.safety = SafetyLayer(cfg.safety, lidar_mount=lidar_mount(cfg.lidar) if lidar is not None else None)
        self.link = LinkGuard()  # after a workstation link loss, no motion until a fresh `resume`
        self.safety.add_gate(self.link.gate)
        self.frames = RobotFrames.from_config(cfg)  # every frame id this robot publishes (common/ros/frames.py)
        self.base_loop = BaseLoop(self.wire, self.devices.base, self.safety, cfg.base, frames=self.frames,
                                  covariance=OdometryCovariance(cfg.base, cfg.roboclaw), clock_ns=self.devices.clock_ns)
        self.streamer = CameraStreamer(self.wire, self.devices.source,
                                       Intrinsics.from_config(cfg.camera), ImageCodec.from_config(cfg.codecs),
                                       fps=cfg.camera.fps, frame_id=self.frames.color_optical,
                                       depth_frame_id=self.frames.depth_optical,
                                       max_frames=cfg.camera_source.max_frames)
        self.bus.produces(keys.COLOR, keys.DEPTH, keys.ODOM, keys.TF, keys.TF_STATIC, keys.CAMERA_INFO,
                          keys.DEPTH_CAMERA_INFO, keys.SCAN)
        self.wire.subscribe(keys.CMD_VEL, self._on_cmd_vel)
        self.wire.subscribe(keys.ESTOP, self._on_estop)
        s = cfg.safety
        self.joystick = (JoystickEStop(s.joystick, self.safety.on_estop, estop_button=s.estop_button,
                                       release_button=s.release_button, engage_on_loss=s.estop_on_joystick_loss,
                                       retry_s=s.joystick_retry_s) if s.joystick is not None else None)
        self.wire.subscribe(keys.RESUME, lambda msg, info: self.link.on_resume(msg))
        self.status = StatusReporter(self.wire, period_s=cfg.status.period_s)
        self.safety.on_change = self._on_safety_change
        self.status.add(self.safety.status)
        self.status.add(self.base_loop.status)
        if hasattr(self.devices.base, "status"):
            self.status.add(self.devices.base.status)
        self.status.add(self.link.status)
        self.link.on_change = self._on_link_change
        self.status.add(self.streamer.status)
        self.status.add(self._wire_status)
        if cfg.access_control.enabled:  # who is connected, and what each identity's grant lets it do here
            self.status.add(AccessStatus(self.wire.session, cfg.robot.namespace, grants_by_identity(cfg.access_control)))
        if self.acl_refusals is not None:
            self.status.add(self.acl_refusals.status)
        if self.devices.sim is not None:  # the simulator is the robot: publish its truth with every frame
            self.devices.sim.on_truth = self._on_truth
            self.bus.produces(keys.SIM_TRUTH)
            self.status.add(self.devices.sim.status)
        if self.devices.pace is not None:  # a paced simulator waits for what the workstation judged
            pace = self.devices.pace
            self.wire.subscribe(keys.TARGET, lambda msg, info: pace.on_judged(m.stamp_ns(msg.header.stamp)))
            self.status.add(pace.status)
        self.cmd_vel_received = 0
        stages = cfg.placement.on("robot")
        self.companion = Companion(companion_command(cfg, stages, config_path=config_file, overrides=overrides)) \
            if stages else None

    def _on_link_change(self, state: str) -> None:
        self.status.publish_now()  # say why at once, not at the next period
        if state == "lost" and self.devices.pace is not None:
            self.devices.pace.forget()  # an outage is no lag: the paced world runs at real time until verdicts return

    def _on_cmd_vel(self, msg: Any, info: SampleInfo) -> None:
        self.cmd_vel_received += 1
        self.safety.on_cmd_vel(float(msg.linear.x), float(msg.angular.z), time.monotonic())

    def _on_estop(self, msg: Any, info: SampleInfo) -> None:
        self.safety.on_estop(bool(msg.data), time.monotonic(), "topic")

    def _on_truth(self, truth: Any) -> None:
        truth.header.frame_id = self.frames.color_optical  # its boxes are in the colour image
        self.wire.publish(keys.SIM_TRUTH, truth)

    def _on_scan(self, scan: Any) -> None:
        scan.header.frame_id = self.frames.laser  # the driver's own name, with the robot's prefix (tf)
        self.wire.publish(keys.SCAN, scan)
        if not hasattr(self.devices.lidar, "on_sector"):  # otherwise the arcs already went to safety
            self.safety.on_scan(scan, time.monotonic())

    def _on_sector(self, scan: Any) -> None:
        self.safety.on_scan(scan, time.monotonic())

    def _on_safety_change(self, decision: Decision) -> None:
        """A stop or limit began or ended: tell the world now, not at the next status tick."""
        if decision.reason:
            log.info("safety: %s", decision.reason)
        self.status.publish_now()

    def _wire_status(self) -> Any:
        bad = self.wire.bad_input.counts
        return m.diagnostic_status("robot/wire", WARN if bad else OK, f"{sum(bad.values())} bad input(s)",
                                   {"cmd_vel_received": self.cmd_vel_received,
                                    **{f"bad:{k}": v for k, v in bad.items()}})

    def start(self) -> "RobotProcess":
        self.wire.announce("robot")
        self.wire.publish(keys.TF_STATIC, m.tf_message(static_transforms(self.cfg, self.frames, m.now_ns())))  # latched
        self.wire.watch_alive("workstation", self.link.on_alive)
        self.bus.connect()
        if self.companion is not None:
            self._start_companion()
        if self.devices.sim is not None and self.cfg.sim.wait_for_workstation_s > 0:
            # the base loop is the simulated world's clock: its scenario starts when a follower can follow
            self._wait_alive("workstation", self.cfg.sim.wait_for_workstation_s)
        self.base_loop.start()
        if self.devices.lidar is not None:
            if hasattr(self.devices.lidar, "on_sector"):
                self.devices.lidar.on_sector(self._on_sector)
            self.devices.lidar.start(self._on_scan)
            self.status.add(self.devices.lidar.status)
        if self.joystick is not None:
            self.joystick.start()
        self.streamer.start()
        self.status.start()
        log.info("robot %s up: listening on %s", self.cfg.robot.namespace, list(self.cfg.zenoh.robot.listen))
        return self

    def _start_companion(self) -> None:
        """Start the companion and wait (bounded) until it is alive, before the base loop — in the simulator
        the base loop is the world's clock, so the scenario starts when the stages placed here can follow."""
        assert self.companion is not None
        self._wait_alive("companion", COMPANION_WAIT_S, start=self.companion.start)

    def _wait_alive(self, role: str, timeout_s: float, *, start: Callable[[], None] | None = None) -> None:
        """Wait (bounded) until a process of ``role`` announces itself (after calling ``start``, if given)."""
        alive = threading.Event()
        self.wire.watch_alive(role, lambda _key, up: alive.set() if up else None)
        if start is not None:
            start()
        log.info("waiting up to %.0f s for the %s", timeout_s, role)
        if not alive.wait(timeout_s):
            log.warning("the %s is not up after %.0f s; starting without waiting for it", role, timeout_s)

    def stop(self) -> None:
        if self.companion is not None:
            self.companion.stop()
        self.streamer.stop()
        if self.joystick is not None:
            self.joystick.stop()
        if self.devices.lidar is not None:
            self.devices.lidar.stop()
        self.base_loop.stop()
        self.status.stop()
        self.wire.close()

    def run(self, stop: threading.Event) -> None:
        from common.cli import wait_for_shutdown

        self.start()
        try:
            wait_for_shutdown(stop)
        finally:
            self.stop()
