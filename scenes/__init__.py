"""Scenes: buildings, UEs and venue in the ``vtopa-scene/1`` format, and use cases.

``load_scene`` validates a file or dict and returns a :class:`Scene`;
``load_cases`` reads the use cases beside it.  See ``docs/scene-format.md``.
"""

from pathlib import Path

from .cases import CASES_FORMAT, VHT160_RATES_MBPS, Case, cases_path_for, load_cases
from .loader import SceneError, load_scene
from .model import FORMAT, UE, Building, Scene

#: The folder holding the shipped scenes (``porto.json``, ``cases.json``).
SCENES_DIR = Path(__file__).resolve().parent

__all__ = ["load_scene", "SceneError", "Scene", "Building", "UE", "FORMAT",
           "load_cases", "Case", "CASES_FORMAT", "VHT160_RATES_MBPS", "cases_path_for",
           "SCENES_DIR"]
