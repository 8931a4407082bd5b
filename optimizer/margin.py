"""The LoS margin's one parser: metres from 0 to ``MAX_LOS_MARGIN_M``, or "auto".

The optimiser's and the vision score's command lines, the campaign file's
``los_margin_m`` and the vision benchmark's ``--los-margins`` all take it;
each reports a refusal in its own way (``los_margin_arg`` for argparse, the
campaign with its file and field).
"""
from __future__ import annotations

import argparse
import math

#: the widest margin accepted (m): wider is no knife edge but a different scene
MAX_LOS_MARGIN_M = 10.0


def parse_los_margin(value: str | float | int) -> float | str:
    """"auto" (``optimizer.api.place_widest_margin``) or metres; ValueError saying why not."""
    refused = lambda got: ValueError(f"expected metres from 0 to {MAX_LOS_MARGIN_M:g} or "
                                     f"'auto', got {got}")
    if isinstance(value, str):
        if value.strip().lower() == "auto":
            return "auto"
        try:
            value = float(value)
        except ValueError:
            raise refused(repr(value)) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise refused(repr(value))
    v = float(value)
    if not (math.isfinite(v) and 0.0 <= v <= MAX_LOS_MARGIN_M):
        raise refused(f"{v:g}")
    return v


def los_margin_arg(text: str) -> float | str:
    """``parse_los_margin`` as an argparse type (``--los-margin M|auto``)."""
    try:
        return parse_los_margin(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
