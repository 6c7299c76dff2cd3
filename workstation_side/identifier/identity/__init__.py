"""``identifier.mode = "identity"``: who a person is, not where their box is (DESIGN §3b) — continuity of the
target's floor track, reachability after a loss, re-identification by appearance."""

from workstation_side.identifier.identity.model import IdentityMode

__all__ = ["IdentityMode"]
