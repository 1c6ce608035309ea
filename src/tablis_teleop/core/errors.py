"""Error classes that carry the data needed to act on them.

Every error the project raises on purpose derives from ``TeleopError`` so
callers can separate expected, reportable failures from bugs.
"""

from __future__ import annotations


class TeleopError(Exception):
    """Base class of all errors raised on purpose by tablis_teleop."""


class ConfigError(TeleopError, ValueError):
    """A configuration value is missing, malformed or out of range.

    Attributes:
        source: file (or other origin, e.g. ``"command line"``) the value came from.
        key: dotted key of the offending entry, e.g. ``"nodes[2].host"``.
        value: the offending value (``None`` when the key is missing).
        reason: human-readable explanation.

    """

    def __init__(self, source: str, key: str, value: object, reason: str) -> None:
        self.source = source
        self.key = key
        self.value = value
        self.reason = reason
        super().__init__(f"{source}: {key}={value!r}: {reason}")


class InputRejected(TeleopError, ValueError):
    """A run-time input (message, sample) was rejected; the caller holds its fallback.

    Attributes:
        field: which part of the input was bad, e.g. ``"left_hand.orientation"``.
        value: the offending value (possibly truncated for logging).
        reason: human-readable explanation.

    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}={value!r}: {reason}")
