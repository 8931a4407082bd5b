"""Import ns-3's Python bindings (cppyy) from the cached ns-3 install.

Tests use them to call ns-3's own models directly, e.g. to check that the
simulator's path loss is what ItuR1411NlosOverRooftop gives for a link.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from types import ModuleType

from .ns3_install import installed_prefix
from .project_build import SCRIPTS_SOURCE, models_library, scenario_library

#: Where ns' loader looks for the system libraries that ns-3 links to.  It
#: globs every directory of PATH and LD_LIBRARY_PATH recursively, so both are
#: narrowed to these (and ns-3's own) while it imports.
_SYSTEM_LIBRARY_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib64")


@functools.lru_cache(maxsize=None)
def load_ns() -> ModuleType:
    """The ``ns`` namespace of the installed ns-3 (imported once per process)."""
    prefix = installed_prefix()
    if prefix is None:
        raise RuntimeError("ns-3 is not set up in this clone: run ./setup.sh")
    libdir = prefix / "lib"
    extra = [str(libdir)] + [d for d in _SYSTEM_LIBRARY_DIRS if Path(d).is_dir()]
    saved = {key: os.environ.get(key) for key in ("LD_LIBRARY_PATH", "PATH")}
    os.environ["LD_LIBRARY_PATH"] = ":".join(extra)
    # cling runs the compiler driver (and sed) to find the standard headers.
    os.environ["PATH"] = ":".join([str(Path(sys.executable).parent), "/usr/bin", "/bin"])
    sys.path.insert(0, str(libdir / "python"))
    cwd = os.getcwd()
    os.chdir(libdir)  # ... and the working directory too
    try:
        from ns import ns  # noqa: PLC0415 - only importable once the paths are set
    finally:
        os.chdir(cwd)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    return ns


@functools.lru_cache(maxsize=None)
def load_vtopa_models() -> ModuleType:
    """``ns`` with the project's own models (ObstacleAwarePropagationLossModel,
    BuildingPrism) loaded from build/ns3-scripts."""
    ns = load_ns()
    _load_project_library(models_library(), "model", "obstacle-aware-propagation-loss-model.h")
    return ns


def _load_project_library(library: Path, source_dir: str, header: str) -> None:
    """Load one of build/ns3-scripts' libraries into cppyy with its header (from
    ns3-scripts/<source_dir>); a clear error when it has not been built."""
    import cppyy  # noqa: PLC0415

    if not library.is_file():
        raise RuntimeError(f"{library} is missing: run ./setup.sh")
    cppyy.add_include_path(str(SCRIPTS_SOURCE / source_dir))
    cppyy.load_library(str(library))
    cppyy.include(header)


@functools.lru_cache(maxsize=None)
def load_vtopa_scenario() -> ModuleType:
    """``ns`` with the project's scenario library (``ns.vtopa.ScenarioNetwork``, the
    network vtopa-scenario simulates) loaded from build/ns3-scripts: the
    co-simulation builds and steps it in this process."""
    ns = load_vtopa_models()
    import cppyy  # noqa: PLC0415

    _load_project_library(scenario_library(), "scenario", "scenario-network.h")
    # ns-3's CreateObject<T> as a plain function: cppyy cannot instantiate it from Python.
    cppyy.cppdef("""
        namespace vtopa_cosim {
        ns3::Ptr<ns3::vtopa::ScenarioNetwork> NewScenarioNetwork(bool mobile) {
            ns3::Ptr<ns3::vtopa::ScenarioNetwork> net = ns3::CreateObject<ns3::vtopa::ScenarioNetwork>();
            net->SetAttribute("MobileNodes", ns3::BooleanValue(mobile));
            net->SetAttribute("AssignStackStreams", ns3::BooleanValue(true));
            return net;
        }
        }""")
    return ns
