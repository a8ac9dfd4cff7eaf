"""The one exception family for the user's mistakes (bad file, bad option, bad model).

The CLI prints a :class:`RoninError` (or any subclass) as a single line and exits non-zero. Any
other exception is a bug and is allowed to show a traceback. The subclasses say which kind of
input was wrong, for callers that want to tell them apart: :class:`DataError` (a log, a ground
truth, a dataset sequence), :class:`ModelError` (an ONNX model), :class:`ConfigError` (a training
config or override), :class:`ExportError` (a checkpoint that cannot be exported faithfully).
"""

from __future__ import annotations


class RoninError(Exception):
    """A problem with the user's input: names the file, what is wrong and how to fix it."""

    def __init__(self, message: str, *, path: str | None = None, hint: str | None = None):
        self.path = path
        self.hint = hint
        self.detail = message
        parts = [f"{path}: {message}" if path else message]
        if hint:
            parts.append(hint)
        super().__init__(" ".join(p.rstrip(".") + "." for p in parts))


class DataError(RoninError):
    """An IMU log, a ground truth or a dataset sequence that cannot be used."""


class ModelError(RoninError):
    """An ONNX file that is not a usable ronin model."""


class ConfigError(RoninError):
    """A training config, override or checkpoint config that is not valid."""


class ExportError(RoninError):
    """A checkpoint whose export would not reproduce it (parity), or cannot be exported."""
