"""What people look like: an appearance descriptor (head/hair, torso, legs colour + height) and its distance.

The tracker associates with it and keeps a running descriptor per track; the identifier re-identifies
with the same descriptors and the same distance.
"""

from workstation_side.appearance.binning import HsvBinning
from workstation_side.appearance.descriptor import PARTS, AppearanceExtractor, Descriptor, Descriptors
from workstation_side.appearance.distance import AppearanceDistance

__all__ = ["HsvBinning", "AppearanceExtractor", "AppearanceDistance", "Descriptor", "Descriptors", "PARTS"]
