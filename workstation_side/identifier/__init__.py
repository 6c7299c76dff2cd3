"""The target identifier (DESIGN §3 and §3b): which tracked person is the operator's target, frame by frame.

A library without transport: perception feeds it :class:`Observation` s and reads :class:`Verdict` s.
"""

from workstation_side.identifier.frame import Frame, Observation, Verdict
from workstation_side.identifier.identifier import TargetIdentifier

__all__ = ["TargetIdentifier", "Observation", "Verdict", "Frame"]
