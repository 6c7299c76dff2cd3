"""``identifier.mode = "paper"``: the paper's OzaBoost over its four features (color, height, location, IoU),
with the rules heeler added to it one incident at a time (docs/identifier.md, "Paper mode")."""

from workstation_side.identifier.paper.model import PaperMode

__all__ = ["PaperMode"]
