"""VTOPA's optimiser: where to put the UAV (Algorithm 1 of the paper), and how good it is.

``place(scene, demands_mbps, method="pso", model="paper", seed=0)`` returns a
:class:`Placement` whose ``to_dict()`` is ``vtopa-placement/1``;
``evaluate_at`` scores a given position; ``place_widest_margin`` keeps the
widest LoS margin that costs no served UE; ``place_many(..., uavs=K or "auto")``
places several UAVs, each on its own channel (:mod:`optimizer.multi`).
``python -m optimizer --help`` is the command line.  See docs/optimizer.md.
"""

from .api import build_problem, evaluate_at, place, place_widest_margin
from .methods import METHODS
from .multi import place_many
from .placement import FORMAT, Placement

__all__ = ["place", "place_widest_margin", "place_many", "evaluate_at", "build_problem",
           "Placement", "METHODS", "FORMAT"]
