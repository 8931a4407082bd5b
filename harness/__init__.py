"""The VTOPA co-simulation harness: campaigns of ns-3 runs and their results.

``harness.load``, ``harness.to_xarray`` and ``harness.run`` (docs/api.md) are
imported on first use, so ``import harness`` (and ``python -m harness``)
stays light.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load", "to_xarray", "run"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'harness' has no attribute {name!r}")
