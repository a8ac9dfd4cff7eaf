"""The one exception type for the user's mistakes (bad file, bad option, bad model).

The CLI prints a :class:`RoninError` as a single line and exits non-zero. Any other exception is a
bug and is allowed to show a traceback.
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
