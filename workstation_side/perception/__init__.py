"""The perception stage: detect → track → features → identify; target selection; TargetState messages."""

from workstation_side.perception.stage import PerceptionStage

__all__ = ["PerceptionStage"]
