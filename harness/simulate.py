"""Run one ns-3 simulation of a run spec and summarise its result.

The scenario program does the simulating; this module finds it, runs it as a
plain process, relays its errors, and prints a short per-UE table.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

from .project_build import scenario_binary

RESULT_FORMAT = "vtopa-result/1"
#: Exit status of the scenario program for an invalid spec.
EXIT_BAD_SPEC = 2


class SimulationError(RuntimeError):
    """A run failed; ``bad_spec`` tells an invalid spec from a crash."""

    def __init__(self, message: str, returncode: int | None = None, stderr: str = ""):
        super().__init__(message)
        self.returncode = returncode
        self.stderr = stderr

    @property
    def bad_spec(self) -> bool:
        return self.returncode == EXIT_BAD_SPEC


def find_scenario() -> Path:
    """The built scenario program, or a SimulationError saying how to build it."""
    binary = scenario_binary()
    if not binary.is_file() or not os.access(binary, os.X_OK):
        raise SimulationError(
            f"the ns-3 scenario program is not built ({binary} is missing).\n"
            "Build it (and ns-3, if needed) with:  ./setup.sh"
        )
    return binary


def run_simulation(spec: str | Path, result: str | Path, timeout: float | None = None) -> dict:
    """Simulate ``spec`` (a vtopa-run/1 file), write ``result`` and return it.

    The result is written by the scenario program to a temporary file and
    moved into place only when the run succeeded, so ``result`` is either
    complete or absent.
    """
    binary = find_scenario()
    spec = Path(spec)
    result = Path(result)
    result.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=result.name + ".", suffix=".part", dir=result.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        proc = subprocess.run(
            [str(binary), f"--spec={spec}", f"--result={tmp}"],
            capture_output=True, text=True, timeout=timeout,
        )
        if proc.returncode != 0:
            message = proc.stderr.strip() or f"the scenario program exited with status {proc.returncode}"
            raise SimulationError(message, proc.returncode, proc.stderr)
        data = json.loads(tmp.read_text())
        if data.get("format") != RESULT_FORMAT:
            raise SimulationError(f"{binary} wrote format {data.get('format')!r}, expected {RESULT_FORMAT}")
        tmp.replace(result)
        return data
    except subprocess.TimeoutExpired as exc:
        raise SimulationError(f"{spec}: the simulation exceeded its time limit of {timeout} s",
                              None, (exc.stderr or b"").decode(errors="replace") if isinstance(exc.stderr, bytes) else (exc.stderr or "")) from exc
    finally:
        tmp.unlink(missing_ok=True)


def format_result(result: dict) -> str:
    """A short human-readable summary of a vtopa-result/1 document."""
    phy = result["phy"]
    uav = ", ".join(f"{v:g}" for v in result["uav"])
    lines = [
        f"UAV at ({uav})  run {result['run']}  ns-3 {result['ns3_version']}  "
        f"{phy.get('standard', '802.11')} channel {phy['channel_number']}, "
        f"{phy['channel_width_mhz']} MHz at {phy['frequency_mhz']} MHz, GI {phy['guard_interval_ns']} ns",
        f"{'UE':<8} {'link':<5} {'dist m':>7} {'loss dB':>8} {'SNR dB':>7} {'MCS':>4} "
        f"{'offered':>8} {'thrpt':>8} {'delay ms':>9} {'lost':>7}",
    ]
    for ue in result["ues"]:
        mcs = "-" if ue.get("mcs") is None else str(ue["mcs"])
        lines.append(
            f"{ue['id']:<8} {'LoS' if ue['los'] else 'NLoS':<5} {ue.get('distance_m', float('nan')):7.1f} "
            f"{ue['path_loss_db']:8.1f} {ue['snr_db']:7.1f} {mcs:>4} {ue['offered_mbps']:8.1f} "
            f"{ue['throughput_mbps']:8.1f} {ue['mean_delay_ms']:9.3f} {ue['lost_packets']:7d}"
        )
    agg = result["aggregate"]
    lines.append(
        f"aggregate: {agg['throughput_mbps']:.1f} of {agg.get('offered_mbps', float('nan')):.1f} Mbit/s received, "
        f"mean delay {agg['mean_delay_ms']:.3f} ms; "
        f"{result.get('events', 0):,} events in {result['wall_seconds']:.2f} s"
    )
    if result.get("idle_ues"):
        lines.append(f"idle (no demand): {', '.join(result['idle_ues'])}")
    return "\n".join(lines)
