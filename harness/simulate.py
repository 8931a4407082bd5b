"""Run one ns-3 simulation of a run spec and summarise its result.

The scenario program does the simulating; this module finds it, runs it as a
plain process, relays its errors, and prints a short per-UE table.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path

from .children import die_with_parent, work_dir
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


def _size_problem(scene: object) -> str | None:
    """The first size limit (docs/limits.md) a scene dict exceeds, as "field: problem"."""
    from scenes.loader import LIMITS

    if not isinstance(scene, dict):
        return None
    checks = [("buildings", scene.get("buildings"), "buildings", "buildings"),
              ("ues", scene.get("ues"), "ues", "UEs")]
    for i, b in enumerate(scene.get("buildings") or [] if isinstance(scene.get("buildings"), list) else []):
        if isinstance(b, dict):
            checks.append((f"buildings[{i}].bottom_corners", b.get("bottom_corners"),
                           "vertices_per_footprint", "vertices"))
    for field, value, limit, what in checks:
        if isinstance(value, list) and len(value) > LIMITS[limit]:
            return (f"{field}: has {len(value)} {what}; at most {int(LIMITS[limit])} are supported "
                    "(docs/limits.md)")
    return None


def _check_sizes(doc: object, spec: Path, label: str) -> None:
    """Refuse a spec beyond the size limits before a process starts: the
    scenario program's time and memory grow with the scene."""
    if not isinstance(doc, dict):
        return
    scene, where = doc.get("scene"), f"{label}: scene."
    if isinstance(scene, str):
        path = Path(scene) if Path(scene).is_absolute() else spec.resolve().parent / scene
        try:
            if path.stat().st_size > MAX_SPEC_BYTES:
                raise SimulationError(f"{path}: larger than {MAX_SPEC_BYTES} bytes (docs/limits.md)",
                                      EXIT_BAD_SPEC)
            scene, where = json.loads(path.read_bytes().decode("utf-8")), f"{path}: "
        except (OSError, ValueError, RecursionError):
            return                          # the scenario program reports it
    problem = _size_problem(scene)
    if problem is not None:
        raise SimulationError(where + problem, EXIT_BAD_SPEC)


#: Largest spec or scene file handed to the scenario program (bytes).
MAX_SPEC_BYTES = 64 * 1024 * 1024


def _stage_spec(spec: Path, staged: Path | None, label: str) -> None:
    """Copy the spec to ``staged``; a scene given by a relative path is made
    absolute (relative to the original spec), since the copy lives elsewhere.
    A spec beyond the size limits is refused here (SimulationError, exit 2)."""
    if spec.stat().st_size > MAX_SPEC_BYTES:
        raise SimulationError(f"{label}: larger than {MAX_SPEC_BYTES} bytes (docs/limits.md)",
                              EXIT_BAD_SPEC)
    raw = spec.read_bytes()
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError):
        doc = None                          # the scenario program reports it
    _check_sizes(doc, spec, label)
    if staged is None:
        return
    if isinstance(doc, dict) and isinstance(doc.get("scene"), str) \
            and not Path(doc["scene"]).is_absolute():
        doc["scene"] = str((spec.resolve().parent / doc["scene"]).resolve())
        staged.write_text(json.dumps(doc))
    else:
        staged.write_bytes(raw)


def _check_spec(spec: Path, label: str) -> None:
    """Refuse a spec that breaks harness/run-schema.json or its scene's schema before
    a process starts (harness/runspec.py); the scenario program checks it again."""
    from scenes import SceneError

    from .runspec import check_spec

    try:
        check_spec(spec, label=label)
    except SceneError as exc:
        raise SimulationError(str(exc), EXIT_BAD_SPEC) from None


def _relabel(text: str, label: str) -> str:
    """The scenario program names the staged copy; name the user's spec instead."""
    pattern = r"(^|error: )" + re.escape(STAGED_SPEC) + r"(?=:)"
    return re.sub(pattern, lambda m: m.group(1) + label, text, flags=re.M)


#: What ns-3.37's own faults print (release build, so its NS_ASSERTs are off): an
#: NS_FATAL/NS_ABORT ("msg=... file=..."), "Invalid WifiPhy state" when its MAC starts a
#: transmission during another, std::bad_alloc from a BlockAck agreement it cannot find
#: (HtFrameExchangeManager::EndReceiveAmpdu), or a C++ terminate.
NS3_FAULT_PATTERNS = (re.compile(r"msg=.*file=.*/src/"), re.compile(r"Invalid WifiPhy state"),
                      re.compile(r"std::bad_alloc"), re.compile(r"terminate called"))


def _with_fault_hint(message: str, returncode: int, label: str) -> str:
    """A failure that ns-3 itself raised while simulating an accepted spec, said so,
    with what avoids it (the spec is not at fault; docs/limits.md)."""
    if returncode == EXIT_BAD_SPEC or not any(p.search(message) for p in NS3_FAULT_PATTERNS):
        return message
    return (f"{message}\n{label}: ns-3 failed while simulating this spec (exit status "
            f"{returncode}); the spec was accepted. This is one of ns-3.37's rare internal "
            "faults in its Wi-Fi MAC: it recurs for the same spec and run number, and "
            "another run number (seed) or a position a metre away avoids it "
            "(docs/limits.md, \"ns-3's own faults\").")


def _install(data: dict, result: Path) -> None:
    """Write the finished result into place atomically, with the umask's mode."""
    from .atomic import FILE_MODE

    result.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=result.name + ".", suffix=".part", dir=result.parent)
    try:
        os.fchmod(fd, FILE_MODE)
        with os.fdopen(fd, "w") as out:
            json.dump(data, out, indent=2)
            out.write("\n")
        os.replace(tmp, result)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


#: Names of the staged spec and result inside the work directory: relative and
#: without spaces, because ns-3's CommandLine cuts a value at a space.
STAGED_SPEC = "spec.json"
STAGED_RESULT = "result.json"


def run_simulation(spec: str | Path, result: str | Path, timeout: float | None = None,
                   label: str | None = None, workdir: Path | None = None) -> dict:
    """Simulate ``spec`` (a vtopa-run/1 file), write ``result`` and return it.

    The scenario program runs in a private work directory (or ``workdir``)
    on a copy of the spec, with relative paths free of spaces, and dies with
    this process.  The result is moved into place only when the run
    succeeded, so ``result`` is either complete or absent.  ``label`` names
    the spec in messages (default: its path).
    """
    binary = find_scenario()
    spec = Path(spec)
    result = Path(result)
    label = label or str(spec)
    from .runspec import timeout_problem

    if timeout_problem(timeout):
        raise SimulationError(f"timeout: {timeout_problem(timeout)}", EXIT_BAD_SPEC)
    with contextlib.ExitStack() as stack:
        work = workdir if workdir is not None else stack.enter_context(work_dir("run"))
        try:
            staged = work / STAGED_SPEC
            _stage_spec(spec, None if spec.resolve() == staged.resolve() else staged, label)
        except OSError as exc:
            raise SimulationError(f"{label}: cannot read the run spec: {exc.strerror or exc}") from exc
        _check_spec(spec, label)
        try:
            proc = subprocess.run(
                [str(binary), f"--spec={STAGED_SPEC}", f"--result={STAGED_RESULT}"],
                capture_output=True, text=True, errors="replace", timeout=timeout, cwd=work,
                preexec_fn=die_with_parent(),
            )
        except subprocess.TimeoutExpired as exc:
            stderr = exc.stderr.decode(errors="replace") if isinstance(exc.stderr, bytes) else (exc.stderr or "")
            raise SimulationError(f"{label}: the simulation exceeded its time limit of {timeout} s",
                                  None, stderr) from exc
        if proc.returncode != 0:
            stderr = _relabel(proc.stderr, label)
            message = stderr.strip() or f"the scenario program exited with status {proc.returncode}"
            raise SimulationError(_with_fault_hint(message, proc.returncode, label),
                                  proc.returncode, stderr)
        try:
            data = json.loads((work / STAGED_RESULT).read_text())
        except (OSError, ValueError) as exc:
            raise SimulationError(f"{label}: the scenario program wrote no valid result ({exc})") from exc
        if not isinstance(data, dict) or data.get("format") != RESULT_FORMAT:
            raise SimulationError(f"{binary} wrote format {data.get('format') if isinstance(data, dict) else None!r}, "
                                  f"expected {RESULT_FORMAT}")
        if data.get("spec") == STAGED_SPEC:
            data["spec"] = str(spec)        # the user's spec, not the staged copy
        try:
            _install(data, result)
        except OSError as exc:
            raise SimulationError(f"{result}: cannot write the result: {exc.strerror or exc}") from exc
        return data


#: Wall seconds per unit of :func:`expected_cost`: the median of the committed
#: campaign's 122 runs (results/paper-porto, 2 runs at a time on 2 cores).
DEFAULT_RATE_S = 0.24


def expected_cost(spec: dict) -> float:
    """A run's relative wall time: simulated seconds x sqrt(1 + offered Mbit/s).  The
    square root because ns-3's work follows the frames sent, which saturate: on the
    committed campaign it orders the runs' times better than the offered load does."""
    demands = spec.get("demands_mbps")
    offered = sum(float(v) for v in (demands.values() if isinstance(demands, dict) else [])
                  if isinstance(v, (int, float)) and v > 0)
    duration = spec.get("duration_s", 10.0)
    return float(duration if isinstance(duration, (int, float)) else 10.0) * (1.0 + offered) ** 0.5


def run_with_progress(spec: str | Path, result: str | Path, timeout: float | None = None,
                      stream=None, every_s: float = 5.0, after_s: float = 3.0) -> dict:
    """:func:`run_simulation`, with a line on ``stream`` (stderr) every ``every_s``
    seconds once the run has taken ``after_s``: elapsed time against an estimate, so
    that a long run does not look hung (the scenario program itself is silent)."""
    import sys
    import threading

    stream = stream if stream is not None else sys.stderr
    find_scenario()  # as run_simulation: a missing program first, then a bad spec
    _check_spec(Path(spec), str(spec))  # the estimate below reads fields a bad spec may lack
    try:
        doc = json.loads(Path(spec).read_text())
        doc = doc if isinstance(doc, dict) else {}
    except (OSError, ValueError, RecursionError):
        doc = {}
    expected = DEFAULT_RATE_S * expected_cost(doc)
    about = (f"{doc.get('duration_s', 10.0):g} s simulated, {len(doc.get('demands_mbps') or {})} "
             f"sending UEs")
    done = threading.Event()
    outcome: dict = {}

    def work() -> None:
        try:
            outcome["result"] = run_simulation(spec, result, timeout=timeout)
        except BaseException as exc:  # handed to the caller's thread below
            outcome["error"] = exc
        finally:
            done.set()

    start = time.monotonic()
    threading.Thread(target=work, name="vtopa-simulate", daemon=True).start()
    if not done.wait(after_s):
        while True:  # a line at after_s, then one every every_s until the run ends
            elapsed = time.monotonic() - start
            left = (f"about {expected - elapsed:.0f} s left" if expected > elapsed
                    else "longer than estimated")
            print(f"simulating ({about}): {elapsed:.0f} s elapsed of about {expected:.0f} s, {left}",
                  file=stream, flush=True)
            if done.wait(every_s):
                break
    if "error" in outcome:
        raise outcome["error"]
    return outcome["result"]


def _ms(value, width: int) -> str:
    """A delay in ms, or "-" when there is none (a UE that received nothing)."""
    return f"{'-':>{width}}" if value is None else f"{value:{width}.3f}"


def format_result(result: dict) -> str:
    """A short human-readable summary of a vtopa-result/1 document."""
    phy = result["phy"]
    uav = ", ".join(f"{v:g}" for v in result["uav"])
    several = result.get("uavs")
    if several:
        lines = [f"{len(several)} UAVs  run {result['run']}  ns-3 {result['ns3_version']}  "
                 f"{phy.get('standard', '802.11')}, GI {phy['guard_interval_ns']} ns, association "
                 f"{result.get('association', {}).get('rule', '?')}"]
        for u in several:
            agg = u["aggregate"]
            lines.append(f"  UAV {u['index']} at ({', '.join(f'{v:g}' for v in u['position'])})  "
                         f"'{u['ssid']}' channel {u['channel_number']}, {u['channel_width_mhz']} MHz at "
                         f"{u['frequency_mhz']} MHz: {len(u['associated_ues'])} of "
                         f"{len(u['assigned_ues'])} UEs associated, {u['served_ues']} served, "
                         f"{agg['throughput_mbps']:.1f} of {agg['offered_mbps']:.1f} Mbit/s")
    else:
        lines = [
            f"UAV at ({uav})  run {result['run']}  ns-3 {result['ns3_version']}  "
            f"{phy.get('standard', '802.11')} channel {phy['channel_number']}, "
            f"{phy['channel_width_mhz']} MHz at {phy['frequency_mhz']} MHz, GI {phy['guard_interval_ns']} ns"]
    lines.append(f"{'UE':<8} {'UAV ' if several else ''}{'link':<5} {'dist m':>7} {'loss dB':>8} "
                 f"{'SNR dB':>7} {'MCS':>4} {'offered':>8} {'thrpt':>8} {'mean ms':>9} {'p95 ms':>9} "
                 f"{'lost':>7}")
    for ue in result["ues"]:
        mcs = "-" if ue.get("mcs") is None else str(ue["mcs"])
        at = (f"{'-' if ue.get('uav') is None else ue['uav']:>3} " if several else "")
        lines.append(
            f"{ue['id']:<8} {at}{'LoS' if ue['los'] else 'NLoS':<5} {ue.get('distance_m', float('nan')):7.1f} "
            f"{ue['path_loss_db']:8.1f} {ue['snr_db']:7.1f} {mcs:>4} {ue['offered_mbps']:8.1f} "
            f"{ue['throughput_mbps']:8.1f} {_ms(ue.get('mean_delay_ms'), 9)} {_ms(ue.get('p95_delay_ms'), 9)} "
            f"{ue['lost_packets']:7d}"
        )
    agg = result["aggregate"]
    delay = ("no packet received" if agg.get("mean_delay_ms") is None
             else f"mean delay {agg['mean_delay_ms']:.3f} ms")
    if agg.get("p95_delay_ms") is not None:
        delay += f" (p50 {agg['p50_delay_ms']:.3f}, p95 {agg['p95_delay_ms']:.3f})"
    window = result.get("measurement", {}).get("window_s")
    lines.append(
        f"aggregate: {agg['throughput_mbps']:.1f} of {agg.get('offered_mbps', float('nan')):.1f} Mbit/s received"
        + (f" in [{window[0]:g}, {window[1]:g}] s" if window else "")
        + f", {delay}; "
        f"{result.get('events', 0):,} events in {result['wall_seconds']:.2f} s"
    )
    if result.get("idle_ues"):
        lines.append(f"idle (no demand): {', '.join(result['idle_ues'])}")
    return "\n".join(lines)
