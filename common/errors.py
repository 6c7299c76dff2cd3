"""The exception hierarchy of heeler.

Every error heeler raises on purpose derives from :class:`HeelerError`, so a caller can
catch "anything heeler refused" without catching programming errors.
"""

from __future__ import annotations


class HeelerError(Exception):
    """Base of every error heeler raises on purpose."""


class ConfigError(HeelerError):
    """A configuration or scenario file is missing, malformed or out of range.

    The message is one line that names the file, the key, the value and what is allowed.
    """

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path = path
        self.key = key
        self.reason = message
        where = f"{path}: {key}" if key else path
        sep = " " if message.startswith("= ") else ": "
        super().__init__(f"{where}{sep}{message}")


class WireError(HeelerError):
    """A payload from the wire could not be turned into a message."""


class ConnectTimeout(WireError):
    """Nobody answered at the endpoints a client connects to within the time it was given (exit code 3)."""


class DecodeError(WireError):
    """CDR bytes that do not deserialise as the expected message type."""


class CodecError(WireError):
    """An image payload that is corrupt or does not match its declared format."""


class DeviceError(HeelerError):
    """A serial device misbehaved: no answer, bad checksum, unexpected reply."""


class ModelError(HeelerError):
    """A model file is missing, unreadable or not the model heeler expects."""


class SelectionError(HeelerError, ValueError):
    """A target selection that names no person of the frame (unknown track id, empty pixel)."""


class BagError(HeelerError):
    """A recording that cannot be written, read or repaired (missing, not rosbag2/MCAP, damaged)."""
