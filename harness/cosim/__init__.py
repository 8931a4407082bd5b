"""Co-simulation in time: UEs that move, demands that change, a UAV that re-plans and
flies, ns-3 in the loop (docs/cosim.md).

``load_spec`` reads a ``vtopa-cosim/1`` spec, ``run_policy`` co-simulates one policy,
``write_outputs`` writes the time series, the summary and the figures; a controller
is any class with ``reset(context)`` and ``decide(observation)``
(:mod:`harness.cosim.policies`).
"""

from .errors import CosimError
from .loop import COLUMNS, run_policy
from .outputs import write_outputs
from .policies import Controller, CosimContext, Measurement, Observation
from .spec import FORMAT, POLICIES, CosimSpec, load_spec

__all__ = ["CosimError", "COLUMNS", "run_policy", "write_outputs", "Controller", "CosimContext",
           "Measurement", "Observation", "FORMAT", "POLICIES", "CosimSpec", "load_spec"]
