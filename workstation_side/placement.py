"""The placeable stages by name (``[placement]`` says which host runs which: ``cfg.placement.on(host)``)."""

from __future__ import annotations

from typing import Sequence

from common.config import HeelerConfig
from common.config.workstation import PLACEABLE
from common.stage import Stage


def build_stages(cfg: HeelerConfig, names: Sequence[str], *, detector=None) -> list[Stage]:
    """The stages called ``names`` (pipeline order kept); ValueError for an unknown name."""
    unknown = sorted(set(names) - set(PLACEABLE))
    if unknown:
        raise ValueError(f"unknown stage(s) {', '.join(unknown)}; placeable stages are {', '.join(PLACEABLE)}")
    stages: list[Stage] = []
    if "perception" in names:
        from workstation_side.perception import PerceptionStage

        stages.append(PerceptionStage(cfg, detector=detector))
    if "control" in names:
        from workstation_side.control import FollowController

        stages.append(FollowController(cfg))
    return stages
