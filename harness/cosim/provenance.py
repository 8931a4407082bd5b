"""Where a co-simulation's results come from, and whose directory it writes into.

``manifest.json`` records the commit (and whether tracked files differed from
it), the simulator, the spec and the files it reads, the command and the
machine's load, so that committed results can be traced to the code that
made them.  A directory that holds files but no co-simulation output is
refused (unless ``--force``): writing there would mix our files with someone
else's.  Files an earlier co-simulation wrote into the directory and this
one does not (another policy's trajectory, an old comparison) are removed,
so the directory never shows two runs at once.
"""

from __future__ import annotations

import datetime as dt
import json
import os
from pathlib import Path
from typing import Any

from harness.ns3_install import sha256_file

from .errors import CosimError
from .spec import CosimSpec

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "vtopa-cosim-manifest/1"
#: The files a co-simulation may write (relative to its directory, glob patterns).
OUTPUTS = ("timeseries.csv", "summary.json", "compare.md", "compare.csv", MANIFEST,
           "figures/timeseries.png", "figures/compare.png", "figures/trajectory-*.png")


def _sha256(path: Path) -> str | None:
    try:
        return sha256_file(path)[:16]
    except OSError:
        return None


def _is_cosim_output(out: Path) -> bool:
    """True when ``out`` holds a co-simulation's summary or manifest."""
    for name, fmt in (("summary.json", "vtopa-cosim-summary/1"), (MANIFEST, MANIFEST_FORMAT)):
        try:
            doc = json.loads((out / name).read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and doc.get("format") == fmt:
            return True
    return False


def check_output_dir(out: Path) -> None:
    """A CosimError if ``out`` holds files that no co-simulation wrote."""
    if not out.exists():
        return
    if not out.is_dir():
        raise CosimError(f"{out}: exists and is not a directory; choose another -o DIR")
    if any(out.iterdir()) and not _is_cosim_output(out):
        raise CosimError(f"{out}: holds files but no co-simulation's results (no summary.json of "
                         "vtopa-cosim-summary/1); writing there would mix them: choose another -o DIR, "
                         "or pass --force to write into it anyway")


def remove_stale(out: Path, written: list[Path]) -> list[Path]:
    """Delete the co-simulation files in ``out`` that this run did not write."""
    keep = {Path(p).resolve() for p in written}
    gone = []
    for pattern in OUTPUTS:
        for p in out.glob(pattern):
            if p.is_file() and p.resolve() not in keep:
                p.unlink()
                gone.append(p)
    return gone


def input_files(cs: CosimSpec) -> dict[str, str | None]:
    """The files the spec reads (itself, the scene, the trace, the demand schedule): their digests."""
    doc, files = cs.doc, {}
    if isinstance(cs.scene_ref, str):
        files["scene"] = Path(cs.scene_ref)
    mob = doc.get("mobility")
    if isinstance(mob, dict) and isinstance(mob.get("file"), str):
        files["mobility"] = cs.base / mob["file"]
    if isinstance(doc.get("demand_schedule"), str):
        files["demand_schedule"] = cs.base / doc["demand_schedule"]
    return {k: _sha256(p) for k, p in files.items()}


def load_average() -> list[float] | None:
    """The 1, 5 and 15 min load averages (None where the OS has none)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def manifest(cs: CosimSpec, spec_path: Path, out: Path, command: list[str], policies: list[str],
             backend: str, started: float, seconds: float, load_start: list[float] | None) -> dict[str, Any]:
    """The manifest of one invocation (git, simulator, inputs, command, load)."""
    from harness.calibrate import simulator_identity
    from harness.runner import git_commit

    sim: dict[str, Any] = {"backend": backend}
    if backend == "ns3":
        sim.update(simulator_identity())
    return {
        "format": MANIFEST_FORMAT,
        "git": git_commit(out),
        "simulator": sim,
        "spec": {"path": str(spec_path), "sha256": _sha256(spec_path), **{f"{k}_sha256": v for k, v in
                                                                         input_files(cs).items()}},
        "policies": policies,
        "command": command,
        "started": dt.datetime.fromtimestamp(started, dt.timezone.utc).isoformat(timespec="seconds"),
        "seconds": round(seconds, 1),
        "machine": {"cpus": os.cpu_count(), "load_average_start": load_start,
                    "load_average_end": load_average()},
    }
