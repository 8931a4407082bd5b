"""The co-simulation's one error type: a bad spec, trace, schedule or controller."""

from __future__ import annotations

from scenes import SceneError


class CosimError(SceneError):
    """An input that cannot be co-simulated; the message names the file, the field
    (or line) and the fix.  A SceneError, so scene problems read the same."""
