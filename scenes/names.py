"""Names that become parts of file names: one rule for all of them.

A scene name, a case or workload name, a campaign name or a position name
ends up in a path (``results/<campaign>/``, ``placements/<scene>-<case>.json``,
``figures/<scene>-<case>-...png``).  A name with a slash, an absolute path or
``..`` would write outside the output directory, so every such name goes
through :func:`check_name` (refuse, for names the user types into a campaign)
or :func:`slug` (map, for free-text labels such as a scene's name).
"""

from __future__ import annotations

import hashlib
import re
from typing import Any

#: Letters, digits, ``.``, ``_``, ``+`` and ``-``; at most MAX_NAME_LENGTH characters.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_.+-]+")
MAX_NAME_LENGTH = 100
_BAD_CHARS = re.compile(r"[^A-Za-z0-9_.+-]+")


class NameError_(ValueError):
    """A name that cannot be part of a file name."""


def name_problem(value: Any) -> str | None:
    """Why ``value`` is not a safe file-name part, or None if it is."""
    if not isinstance(value, str):
        return f"expected a string, got {type(value).__name__} {value!r}"
    if not value:
        return "is empty"
    if len(value) > MAX_NAME_LENGTH:
        return f"is {len(value)} characters long (at most {MAX_NAME_LENGTH})"
    if not NAME_PATTERN.fullmatch(value):
        return f"{value!r} has characters other than letters, digits, . _ + -"
    if value.startswith("."):
        return f"{value!r} starts with a dot (hidden files, '.' and '..' are not names)"
    return None


def check_name(value: Any, where: str) -> str:
    """``value`` if it is a safe file-name part, else a NameError_ naming ``where`` and the fix."""
    problem = name_problem(value)
    if problem is not None:
        raise NameError_(f"{where}: {problem}; it becomes part of a file name, so use letters, "
                         "digits, . _ + - (not starting with a dot), e.g. 'my-sweep'")
    return value


def slug(value: str) -> str:
    """A safe file-name part for a free-text label: the label itself when it is
    safe, else its safe characters plus a short hash (so two labels that differ
    only in unsafe characters do not share a file)."""
    if name_problem(value) is None:
        return value
    base = _BAD_CHARS.sub("-", str(value)).lstrip(".-")[:MAX_NAME_LENGTH - 9] or "unnamed"
    digest = hashlib.sha256(str(value).encode("utf-8", "surrogatepass")).hexdigest()[:8]
    return f"{base}-{digest}"
