"""The follow controller: keep a distance behind the target, face it, search when it is lost."""

from workstation_side.control.stage import FollowController

__all__ = ["FollowController"]
