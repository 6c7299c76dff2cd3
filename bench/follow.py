"""One following run in lockstep: the simulated robot and the placed stages on two hosts, judged.

    cfg = follow_config(scenario="corridor_blue", seed=3, features=4)
    run = lockstep_follow(cfg)
    print(run.row.status, run.row.rate, run.bytes_crossed())

Both hosts always exist (robot and workstation, joined by :class:`bench.lockstep.HostLink`), so a
run measures what would cross the network for its ``[placement]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from common import keys
from common.config import HeelerConfig, load_config
from common.frames import FramePairer
from bench.evaluation import RunEvaluator, RunRow
from bench.lockstep import LockstepResult, LockstepRunner
from workstation_side.placement import build_stages


def follow_config(base: str | None = None, *, scenario: str = "corridor_blue", seed: int | None = None,
                  features: int = 4, placement: str = "workstation", detector: str = "oracle",
                  overrides: Sequence[str] = ()) -> HeelerConfig:
    """The configuration of a following run in the simulator: target auto-selected, LiDAR on."""
    if features not in (2, 4):
        raise ValueError(f"features must be 2 or 4, not {features}")
    if placement not in ("robot", "workstation"):
        raise ValueError(f"placement must be robot or workstation, not {placement!r}")
    sets = [f'sim.scenario="{scenario}"', f'detector.kind="{detector}"', 'perception.auto_select="nearest"',
            'lidar.kind="sim"', f"identifier.two_features={'true' if features == 2 else 'false'}",
            f'placement.perception="{placement}"', f'placement.control="{placement}"']
    if seed is not None:
        sets.append(f"sim.seed={seed}")
    return load_config(base, overrides=[*sets, *overrides])


@dataclass
class FollowRun:
    """What a lockstep following run produced."""

    row: RunRow
    evaluator: RunEvaluator
    result: LockstepResult
    runner: LockstepRunner
    perception: Any
    control: Any

    def bytes_crossed(self, *, include_sim: bool = False) -> int:
        """Bytes between the hosts (the simulator's truth left out unless asked: a real robot has none)."""
        link = self.runner.link
        assert link is not None
        return link.total(exclude=() if include_sim else (keys.SIM_TRUTH,))

    def bytes_by_topic(self) -> dict[str, int]:
        link = self.runner.link
        assert link is not None
        return {f"{d} {name}": n for (d, name), n in sorted(link.bytes.items())}


def _hosts(cfg: HeelerConfig, encode: bool, detector: Any) -> tuple[list, list, Any, Any]:
    robot = build_stages(cfg, cfg.placement.on("robot"), detector=detector)
    ws = build_stages(cfg, cfg.placement.on("workstation"), detector=detector)
    stages = {s.name: s for s in robot + ws}
    if encode:  # the images are decoded where perception runs
        host = robot if cfg.placement.perception == "robot" else ws
        host.insert(0, FramePairer(tolerance_s=cfg.streams.pair_tolerance_s, window=cfg.streams.pair_window,
                                   shape=(cfg.camera.height, cfg.camera.width)))
    return robot, ws, stages.get("perception"), stages.get("control")


def lockstep_follow(cfg: HeelerConfig, *, encode: bool = False, keep_people: bool = False,
                    max_s: float | None = None, detector: Any = None,
                    on_frame: Callable[[Any], None] | None = None,
                    on_target: Callable[[Any], None] | None = None, timed: bool = False) -> FollowRun:
    """Run ``[sim]``'s scenario until the run can be judged (or its duration, or ``max_s``); judge it.

    ``on_frame(SimFrame)`` after each frame, ``on_target(TargetState)`` for each verdict (live status);
    ``timed``: the runner times every stage and tap too (``run.runner.timing``)."""
    robot, ws, perception, control = _hosts(cfg, encode, detector)
    runner = LockstepRunner(cfg, robot, workstation_stages=ws, encode=encode, timed=timed)
    ev = RunEvaluator(cfg.oracle, camera_fps=cfg.camera.fps, image_width=cfg.camera.width,
                      keep_people=keep_people)
    runner.bus.tap(keys.SIM_TRUTH, ev.on_truth)
    assert runner.workstation_bus is not None
    runner.workstation_bus.tap(keys.TARGET, ev.on_target)
    runner.workstation_bus.tap(keys.DETECTIONS, ev.on_detections)
    if on_target is not None:
        runner.workstation_bus.tap(keys.TARGET, on_target)
    limit = max_s if max_s is not None else runner.world.scenario.spec.duration_s
    result = runner.run(until=lambda f: ev.finished or runner.sim_s >= limit - 1e-9, on_frame=on_frame)
    spec = runner.world.scenario
    fps = perception.timing.fps if perception is not None else math.nan
    row = ev.row(scenario=spec.name, features=2 if cfg.identifier.two_features else 4, seed=spec.seed, fps=fps,
                 sim_ms=1000.0 * runner.sim_wall_s / max(result.frames, 1))
    return FollowRun(row, ev, result, runner, perception, control)
