"""Build the project's own ns-3 code (ns3-scripts/) against the cached ns-3.

The build directory is ``build/ns3-scripts`` in the clone; ninja makes a
second call a no-op.  ``scenario_binary()`` is how the rest of the project
finds the scenario program.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

from .ns3_install import REPO_ROOT, BuildError, cache_root, cpu_seconds, first_error, record_step

SCRIPTS_SOURCE = REPO_ROOT / "ns3-scripts"
SCRIPTS_BUILD = REPO_ROOT / "build" / "ns3-scripts"
SCENARIO_NAME = "vtopa-scenario"
MODELS_LIBRARY = "libvtopa-models.so"
SCENARIO_LIBRARY = "libvtopa-scenario-core.so"


def scenario_binary() -> Path:
    """Path of the scenario program (``$VTOPA_SCENARIO`` overrides)."""
    return Path(os.environ.get("VTOPA_SCENARIO", SCRIPTS_BUILD / SCENARIO_NAME))


def models_library() -> Path:
    """Path of the shared library with the project's ns-3 models."""
    return SCRIPTS_BUILD / MODELS_LIBRARY


def scenario_library() -> Path:
    """Path of the shared library with the scenario (spec reader, network, ledger) that
    the scenario program and the co-simulation both use."""
    return SCRIPTS_BUILD / SCENARIO_LIBRARY


def _configured_prefix() -> str | None:
    cache = SCRIPTS_BUILD / "CMakeCache.txt"
    if not cache.is_file():
        return None
    for line in cache.read_text().splitlines():
        if line.startswith("CMAKE_PREFIX_PATH:"):
            return line.split("=", 1)[1]
    return None


def build_scripts(ns3_prefix: Path, jobs: int | None = None, quiet: bool = False) -> Path:
    """Configure (when needed) and build ns3-scripts; return the scenario binary."""
    wall, cpu = time.monotonic(), cpu_seconds()
    if _configured_prefix() != str(ns3_prefix):
        if not quiet:
            print(f"ns3-scripts: configuring against {ns3_prefix}", flush=True)
        # another ns-3 install: forget what CMake found in the old one (ns3_DIR and
        # the libraries' paths are cached), or the program links the old install
        (SCRIPTS_BUILD / "CMakeCache.txt").unlink(missing_ok=True)
        shutil.rmtree(SCRIPTS_BUILD / "CMakeFiles", ignore_errors=True)
        _run(["cmake", "-S", str(SCRIPTS_SOURCE), "-B", str(SCRIPTS_BUILD), "-G", "Ninja",
              f"-DCMAKE_PREFIX_PATH={ns3_prefix}", "-DCMAKE_BUILD_TYPE=Release",
              "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache"], "configure")
    _run(["cmake", "--build", str(SCRIPTS_BUILD), "-j", str(jobs or os.cpu_count() or 1)], "build")
    record_step("ns3-scripts configure + build", time.monotonic() - wall, cpu_seconds() - cpu)
    binary = SCRIPTS_BUILD / SCENARIO_NAME
    if not quiet:
        print(f"ns3-scripts: {binary} is up to date", flush=True)
    return binary


def _ccache_env() -> dict:
    """ccache in the shared cache, with paths relative to the clone, so that a
    second clone of the project gets hits for every file: no compiling."""
    env = dict(os.environ)
    env.setdefault("CCACHE_DIR", str(cache_root() / "ccache"))
    env.setdefault("CCACHE_BASEDIR", str(REPO_ROOT))
    env.setdefault("CCACHE_NOHASHDIR", "1")
    return env


def _run(cmd: list[str], step: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_ccache_env())
    if proc.returncode != 0:
        log = SCRIPTS_BUILD / f"{step}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(proc.stdout + proc.stderr)
        excerpt = first_error(proc.stdout + proc.stderr)
        raise BuildError(f"ns3-scripts {step} failed:\n{excerpt}\nFull log: {log}")
