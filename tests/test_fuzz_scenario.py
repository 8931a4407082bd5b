"""Fuzzing of the scenario program itself (issue 14).

Mutated run specs and scenes (tests/fuzzkit.py, plus radio values, duplicate
keys and NaN literals) go straight to the built ``vtopa-scenario``, invoked
as harness/simulate.py does (``--spec=spec.json --result=result.json`` in a
work directory).  Each input must give one of two outcomes: a valid result
(exit 0), or exit 2 with one line naming the file and the field.  Never a
signal, another exit status, a traceback or abort, a run past the time limit,
more memory than RLIMIT_AS allows, or a file outside the work directory.
The Python check (harness/runspec.py) reads the same schema, so it must agree:
what the program runs, Python accepts; what Python accepts, the program runs,
except the checks only ns-3 can make (its channel table).

Budget: VTOPA_FUZZ_SCENARIO_EXAMPLES (default 40, about a minute; the CI
budget); a long run (docs/limits.md):
``VTOPA_FUZZ_SCENARIO_EXAMPLES=1000 nice -n 10 ./vtopa test tests/test_fuzz_scenario.py -q``.
With VTOPA_FUZZ_SURVEY=FILE the test does not stop at the first failure: it
appends one JSON line per input (outcome and problems) to FILE, to count the
failures of a whole budget.
"""

from __future__ import annotations

import copy
import datetime as dt
import json
import os
import resource
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from fuzzkit import draw_weird, mutate, to_bytes
from harness.children import die_with_parent
from harness.runspec import SCHEMA as RUN_SCHEMA
from harness.runspec import SpecError, check_spec
from scenes import SceneError
from simkit import building, scene, spec

pytestmark = pytest.mark.ns3

EXAMPLES = int(os.environ.get("VTOPA_FUZZ_SCENARIO_EXAMPLES", "40"))
SURVEY = os.environ.get("VTOPA_FUZZ_SURVEY")
#: Wall-time limit of one run (s): the inputs simulate at most ~1 s.
TIMEOUT_S = 60.0
#: Address-space limit of the scenario program (bytes).
MEMORY_LIMIT = 3 * 1024**3
FUZZ = settings(max_examples=EXAMPLES, deadline=dt.timedelta(seconds=TIMEOUT_S + 10),
                derandomize=EXAMPLES <= 100, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large, HealthCheck.filter_too_much])

SCENE = scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
              {"UE1": (10, 10, 1.5), "UE2": (45, 40, 1.5)}, size=60.0, name="fuzz")
BASE = spec(SCENE, [30, 10, 30], {"UE1": 5.0, "UE2": 0}, duration=0.12, warmup=0.05,
            radio={"tx_power_dbm": 20}, seed=1, metadata={"campaign": "fuzz"})
#: Fields only the scenario program can check (ns-3's channel table).
NS3_ONLY = ("radio.channel_number", "radio.channel_width_mhz", "radio.frequency_hz")
RADIO_KEYS = RUN_SCHEMA["fields"]["radio"]["optional"]
PLAUSIBLE = [1, 12, 20, 36, 40, 42, 50, 80, 114, 160, 400, 800, 1400, 5.25e9, 5.57e9, 2.4e9, 0.001, 90, 91,
             1000000, 1000001, 10000, -50, 50, 1e-9, "Urban", "SubUrban", "Small", "ns3::IdealWifiManager",
             "ns3::MinstrelHtWifiManager", "ns3::ConstantRateWifiManager", "ns3::ArfWifiManager",
             "ns3::NoSuchManager", "ns3::Object", "ns3::WifiRemoteStationManager", True, -0.0]


def _limits() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def _preexec():
    die = die_with_parent()

    def run() -> None:
        _limits()
        if die is not None:
            die()
    return run


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _radio_mutation(doc: Any, data: st.DataObject) -> Any:
    """Set 1-3 radio parameters (the spec's most typed part) to plausible or weird values."""
    if not isinstance(doc, dict):
        return doc
    radio = doc.get("radio") if isinstance(doc.get("radio"), dict) else {}
    for _ in range(data.draw(st.integers(1, 3))):
        key = data.draw(st.sampled_from(RADIO_KEYS))
        radio[key] = data.draw(st.sampled_from(PLAUSIBLE)) if data.draw(st.booleans()) else draw_weird(data)
    doc["radio"] = radio
    return doc


def _geometry(data: st.DataObject) -> dict:
    """A random valid-looking scene (venue of 10 m to 10 km, 0-3 buildings, 1-3 UEs)
    and UAV: ns-3's models (LoS, the ITU street parameters) on geometry the fixed
    scene never has."""
    size = data.draw(st.sampled_from([10.0, 60.0, 500.0, 3000.0, 10000.0]))
    coord = st.floats(0, size, allow_nan=False)
    blds = []
    for i in range(data.draw(st.integers(0, 3))):
        x, y = data.draw(coord), data.draw(coord)
        w, d = data.draw(st.floats(0.01, 200)), data.draw(st.floats(0.01, 200))
        x, y = min(x, size - w) if w < size else 0.0, min(y, size - d) if d < size else 0.0
        w, d = min(w, size), min(d, size)
        blds.append(building(f"B{i}", [(x, y), (x + w, y), (x + w, y + d), (x, y + d)],
                             data.draw(st.floats(0.1, 99.0))))
    ues = {f"UE{i + 1}": (data.draw(coord), data.draw(coord), data.draw(st.floats(0.01, 20)))
           for i in range(data.draw(st.integers(1, 3)))}
    doc = spec(scene(blds, ues, size=size, name="geometry"),
               [data.draw(coord), data.draw(coord), data.draw(st.floats(0.01, 100))],
               {uid: data.draw(st.sampled_from([0.0, 1.0, 58.5, 400.0])) for uid in ues},
               duration=0.12, warmup=0.05)
    if data.draw(st.booleans()):
        doc = _radio_mutation(doc, data)
    return doc


def _text_damage(raw: bytes, data: st.DataObject) -> bytes:
    """Damage JSON can carry that a dict cannot: duplicate keys, NaN/Infinity literals, -0."""
    kind = data.draw(st.sampled_from(["none", "none", "dup", "literal"]))
    if kind == "dup" and raw.startswith(b"{"):
        key = data.draw(st.sampled_from(["uav", "duration_s", "format", "run", "demands_mbps", "radio"]))
        value = data.draw(st.sampled_from([b"[30, 10, 30]", b"1e5", b'"vtopa-run/1"', b"7", b"{}", b"-0"]))
        raw = b'{"' + key.encode() + b'": ' + value + b", " + raw[1:]
    elif kind == "literal":
        old = data.draw(st.sampled_from([b"30.0", b"5.0", b"0.12", b"20", b"1.5"]))
        new = data.draw(st.sampled_from([b"NaN", b"Infinity", b"-Infinity", b"-0", b"1e999", b"true", b'"5"']))
        raw = raw.replace(old, new, 1)
    return raw


def _dumps(doc: Any) -> bytes:
    """The document as JSON bytes (a value too deep for Python's encoder as deep brackets)."""
    try:
        return json.dumps(doc, allow_nan=True).encode()
    except (ValueError, RecursionError):
        return b"[" * 5000


def _python_verdict(path: Path) -> str | None:
    """None if harness.runspec accepts the spec, else its message."""
    try:
        check_spec(path)
    except (SpecError, SceneError) as exc:
        return str(exc)
    return None


def _problems(proc: subprocess.CompletedProcess | None, elapsed: float, work: Path, files: set[str],
              outside: tuple[set[str], set[str]], python: str | None) -> list[str]:
    """Everything wrong with one run's outcome (empty: a valid result or a clear refusal)."""
    if proc is None:
        return [f"no answer within {TIMEOUT_S} s"]
    out = []
    if outside[0] != outside[1]:
        out.append(f"wrote outside its work directory: {sorted(outside[1] ^ outside[0])[:5]}")
    extra = _tree(work) - files - ({"result.json"} if proc.returncode == 0 else set())
    if extra:
        out.append(f"left files in the work directory: {sorted(extra)[:5]}")
    err = proc.stderr
    for bad in ("Traceback", "terminate called", "Aborted", "assert failed", "NS_FATAL", "Segmentation"):
        if bad in err:
            out.append(f"{bad!r} on stderr")
    if proc.returncode == 0:
        try:
            result = json.loads((work / "result.json").read_text(), parse_constant=lambda c: 1 / 0)
            assert result["format"] == "vtopa-result/1"
            for ue in result["ues"]:
                for k in ("path_loss_db", "snr_db", "throughput_mbps", "distance_m"):
                    assert isinstance(ue[k], (int, float)), f"{k} is {ue[k]!r}"
        except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError, AssertionError) as exc:
            out.append(f"exit 0 without a valid result: {exc!r}"[:300])
        if python is not None:
            out.append(f"the program ran what Python refuses: {python[:200]}")
    elif proc.returncode == 2:
        lines = err.strip().splitlines()
        if len(lines) != 1 or not lines[0].startswith("vtopa-scenario: error: "):
            out.append(f"exit 2 without one error line: {err[:300]!r}")
        else:
            msg = lines[0][len("vtopa-scenario: error: "):]
            # The spec (relative, as given) or a file it names (made absolute).
            named = [msg.split(": ")[0]] if msg.startswith("spec.json: ") or msg.startswith("/") else []
            if not named:
                out.append(f"exit 2 without naming the file: {msg[:200]!r}")
            elif not msg[len(named[0]) + 2:].strip():
                out.append(f"exit 2 without naming the field: {msg[:200]!r}")
            if len(msg) > 2000:
                out.append(f"a message of {len(msg)} characters")
            field = msg[len(named[0]) + 2:].split(":")[0] if named else ""
            if python is None and not field.startswith(NS3_ONLY):
                out.append(f"Python accepts what the program refuses: {msg[:200]}")
    else:
        out.append(f"exit status {proc.returncode}: {err[-300:]!r}")
    if elapsed > TIMEOUT_S:
        out.append(f"took {elapsed:.1f} s")
    return out


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz-scenario")


@pytest.fixture(scope="module")
def program(scenario, sandbox) -> Path:
    """A copy of the scenario program: a rebuild of build/ns3-scripts during a long
    fuzz run (another ./vtopa call) must not pull it away mid-run."""
    copy = sandbox / "vtopa-scenario"
    shutil.copy2(scenario, copy)
    return copy


_counter = [0]


@FUZZ
@given(data=st.data())
def test_fuzz_the_scenario_program(program, sandbox, data):
    doc = copy.deepcopy(BASE)
    scene_file = data.draw(st.booleans())
    if scene_file:
        doc["scene"] = "scene.json"
    target = data.draw(st.sampled_from(["spec", "radio", "scene", "geometry"]))
    scene_doc = copy.deepcopy(SCENE)
    if target == "spec":
        doc = mutate(doc, data)
    elif target == "radio":
        doc = _radio_mutation(doc, data)
    elif target == "geometry":
        doc, scene_file = _geometry(data), False
    elif scene_file:
        scene_doc = mutate(scene_doc, data)
    else:
        doc["scene"] = mutate(doc["scene"], data)
    _counter[0] += 1
    work = sandbox / f"run{_counter[0]}"
    work.mkdir()
    raw = _dumps(doc) if target == "geometry" else _text_damage(to_bytes(doc, data), data)
    (work / "spec.json").write_bytes(raw)
    files = {"spec.json"}
    if scene_file:
        (work / "scene.json").write_bytes(to_bytes(scene_doc, data) if target == "scene" else
                                          json.dumps(scene_doc).encode())
        files.add("scene.json")
    python = _python_verdict(work / "spec.json")
    if python is None and isinstance(doc, dict):
        # A valid spec of a long run is not a fuzz finding, just slow.
        d = doc.get("duration_s")
        assume(not isinstance(d, (int, float)) or d <= 1.0)
    before = _tree(sandbox) - {work.name} - {f"{work.name}/{f}" for f in files}
    start = time.perf_counter()
    try:
        proc = subprocess.run([str(program), "--spec=spec.json", "--result=result.json"], cwd=work,
                              capture_output=True, text=True, errors="replace", timeout=TIMEOUT_S,
                              preexec_fn=_preexec(), stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        proc = None
    elapsed = time.perf_counter() - start
    after = {p for p in _tree(sandbox) if not p.startswith(work.name + "/") and p != work.name}
    problems = _problems(proc, elapsed, work, files, (before, after), python)
    if SURVEY:
        with open(SURVEY, "a") as log:
            log.write(json.dumps({"rc": None if proc is None else proc.returncode, "problems": problems,
                                  "stderr": "" if proc is None else proc.stderr[-400:],
                                  "spec": (work / "spec.json").read_bytes()[:600].decode(errors="replace")})
                      + "\n")
    else:
        assert not problems, (problems, (work / "spec.json").read_bytes()[:2000])
    for f in list(work.iterdir()):
        f.unlink()
    work.rmdir()

