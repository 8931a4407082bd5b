"""Cold and warm set-up: where the time of a first ./setup.sh goes, step by step.

    nice -n 19 ./vtopa bench setup --workdir /some/scratch/dir [--tests]

Copies this clone's files into WORKDIR/clone, then runs its ./setup.sh with
throw-away, empty caches: VTOPA_CACHE (ns-3 install, ns-3 source download,
wheels), CCACHE_DIR and PIP_CACHE_DIR all under WORKDIR, and a new .venv.
Each step (apt check, venv, the pip wheels compiled from source, pip install,
fetching the ns-3 source, ns-3 unpack / configure / compile / install,
ns3-scripts) reports its wall time and the CPU time (user + system) of its
processes; the table also gives the whole machine's busy cores during the
step (from /proc/stat, every process, not only ours) and the load average,
so that figures taken while other work loads the machine can be read.
With --tests, the clone's ``./vtopa test -q`` follows (the issue's cold
start: set-up plus the test suite, on every core as ./vtopa test runs it:
pytest-xdist, one test file per worker at a time).  Then a second clone (WORKDIR/clone2)
runs ./setup.sh with the same caches: it must compile nothing (ccache
misses and pip wheel builds are counted).  Writes bench/results/setup.md and
setup.csv.  WORKDIR needs about 3 GB and is left in place (delete it after).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))
from _report import RESULTS, write_report  # noqa: E402


@dataclass
class Step:
    """One timed set-up step."""

    phase: str
    name: str
    wall_s: float
    cpu_s: float
    end: float  # time.time() at its end
    busy_cores: float = float("nan")
    load1: float = float("nan")


class MachineSampler(threading.Thread):
    """Appends a line of /proc/stat's CPU counters and the 1-min load average
    to ``machine.tsv`` every few seconds (the format of a shell loop of
    ``date +%s.%N``, ``head -1 /proc/stat``, ``/proc/loadavg``), so each step
    can be given the machine's load, also when the report is made later."""

    def __init__(self, path: Path, interval: float = 5.0) -> None:
        super().__init__(daemon=True)
        self.path, self.interval = path, interval
        self._halt = threading.Event()

    def sample(self) -> None:
        counters = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
        load1 = Path("/proc/loadavg").read_text().split()[0]
        with open(self.path, "a") as handle:
            handle.write(f"{time.time():.3f} {' '.join(counters)} {load1}\n")

    def run(self) -> None:
        while not self._halt.is_set():
            self.sample()
            self._halt.wait(self.interval)

    def stop(self) -> None:
        self._halt.set()
        self.join()
        self.sample()


def read_samples(path: Path) -> list[tuple[float, float, float]]:
    """(time, busy CPU seconds of the whole machine so far, load1) per sample."""
    samples = []
    if path.is_file():
        tick = os.sysconf("SC_CLK_TCK")
        for line in path.read_text().splitlines():
            fields = line.split()
            if len(fields) < 10:
                continue
            counters = [int(x) for x in fields[1:-1]][:8]
            busy = sum(counters) - counters[3] - counters[4]  # all but idle and iowait
            samples.append((float(fields[0]), busy / tick, float(fields[-1])))
    return samples


def annotate(step: Step, samples: list[tuple[float, float, float]], slack: float = 6.0) -> None:
    """Mean busy cores (every process) and mean load1 during the step."""
    start = step.end - step.wall_s
    inside = [s for s in samples if start - slack <= s[0] <= step.end + slack]
    if len(inside) >= 2 and inside[-1][0] > inside[0][0]:
        step.busy_cores = (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0])
        step.load1 = sum(s[2] for s in inside) / len(inside)


def copy_clone(dest: Path) -> None:
    """A git clone of this clone's HEAD in ``dest``, with the tracked files as they
    are in this working tree (uncommitted edits are measured too, and show as a
    dirty tree).  A real clone, not a copy of the files: the campaign manifest
    records the commit (``git rev-parse HEAD``), and a copy without ``.git``
    recorded none, so the cold clone's test suite differed from a user's clone's
    (tests/test_campaign_run.py::test_smoke_campaign_writes_every_artefact)."""
    subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", str(REPO), str(dest)], check=True)
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    for name in files.decode().split("\0"):
        if not name:
            continue
        source, target = REPO / name, dest / name
        if source.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)
        elif target.is_file():
            target.unlink()  # deleted in this working tree, not yet committed


def children_cpu() -> float:
    """User + system CPU seconds of this process's finished children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_timed(phase: str, name: str, cmd: list[str], cwd: Path, env: dict, log: Path) -> tuple[Step, str]:
    """Run ``cmd`` (output to ``log`` and echoed), return its Step and output;
    the step is also appended to ``$VTOPA_SETUP_TIMES`` of ``env``."""
    print(f"== {phase}: {name}: {' '.join(cmd)}", flush=True)
    wall, cpu = time.monotonic(), children_cpu()
    with open(log, "w") as handle:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert proc.stdout is not None
        for line in proc.stdout:
            handle.write(line)
            sys.stdout.write("   " + line)
        code = proc.wait()
    step = Step(phase, name, time.monotonic() - wall, children_cpu() - cpu, time.time())
    with open(env["VTOPA_SETUP_TIMES"], "a") as handle:
        handle.write(f"{name}\t{round(step.wall_s * 1e6)}\t{round(step.cpu_s * 1e6)}\t{round(step.end * 1e6)}\n")
    if code != 0:
        raise SystemExit(f"bench setup: {name} failed (exit {code}); see {log}")
    return step, log.read_text(errors="replace")


def read_times(path: Path, phase: str) -> list[Step]:
    """The steps setup.sh and the harness recorded in $VTOPA_SETUP_TIMES."""
    steps = []
    if path.is_file():
        for line in path.read_text().splitlines():
            name, wall_us, cpu_us, end_us = line.split("\t")
            steps.append(Step(phase, name, int(wall_us) / 1e6, int(cpu_us) / 1e6, int(end_us) / 1e6))
    return steps


def ccache_stats(env: dict) -> dict[str, int]:
    """ccache's hit and miss counters for CCACHE_DIR of ``env``."""
    out = subprocess.run(["ccache", "--print-stats"], env=env, capture_output=True, text=True).stdout
    stats = dict(line.split("\t", 1) for line in out.splitlines() if "\t" in line)
    return {key: int(stats.get(key, 0)) for key in ("direct_cache_hit", "preprocessed_cache_hit", "cache_miss")}


def setup_once(phase: str, clone: Path, env: dict, work: Path, jobs: int, with_tests: bool) -> str:
    """./setup.sh (and optionally the tests) in ``clone``; returns setup's output.
    Every step lands in ``WORKDIR/<phase>.times``."""
    env = dict(env, VTOPA_SETUP_TIMES=str(work / f"{phase}.times"))
    _, output = run_timed(phase, "./setup.sh, in all", ["./setup.sh", "--jobs", str(jobs)], clone, env,
                          work / f"{phase}-setup.log")
    if with_tests:
        # setup.sh runs again first (quiet, a second): its lines are not the cold set-up's.
        quiet = dict(env, VTOPA_SETUP_TIMES=str(work / f"{phase}-test-setup.times"))
        run_timed(phase, "./vtopa test -q (every core: -n <cores> --dist loadfile --no-loadscope-reorder)", ["./vtopa", "test", "-q"], clone, quiet, work / f"{phase}-test.log")
        with open(env["VTOPA_SETUP_TIMES"], "a") as handle:
            handle.write((work / f"{phase}-test-setup.times").read_text().splitlines()[-1] + "\n")
    return output


def fmt_s(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 90 else f"{seconds:.1f} s"


def second_clone(work: Path, env: dict, jobs: int) -> None:
    """A new clone on the same caches; records in second-clone.json what it compiled."""
    clone = work / "clone2"
    # The same files as the cold clone (this clone may have moved on since).
    shutil.copytree(work / "clone", clone, symlinks=True,
                    ignore=shutil.ignore_patterns(".venv", "build", "__pycache__", ".pytest_cache", ".hypothesis"))
    before = ccache_stats(env)
    output = setup_once("second clone", clone, env, work, jobs, False)
    after = ccache_stats(env)
    facts = {
        "ccache_misses": after["cache_miss"] - before["cache_miss"],
        "ccache_hits": sum(after[k] - before[k] for k in ("direct_cache_hit", "preprocessed_cache_hit")),
        "wheels_built": len(re.findall(r"(compiling|building) .* into a wheel|Building wheel", output)),
        "ns3_built": "building into" in output,
    }
    (work / "second-clone.json").write_text(json.dumps(facts, indent=2) + "\n")


#: How setup.sh's own steps begin (the harness's sub-steps are indented).
TOP_LEVEL = ("Debian", "venv", "pip ", "wait for the ns-3", "ns-3 and")


def report(work: Path, jobs: int, command: str, notes: list[str] | None = None) -> None:
    """bench/results/setup.md and setup.csv from what WORKDIR holds."""
    samples = read_samples(work / "machine.tsv")
    steps = []
    for phase in ("cold", "second clone"):
        phase_steps = read_times(work / f"{phase}.times", phase)
        top = [s for s in phase_steps if s.name.startswith(TOP_LEVEL)]
        if top and not any(s.name.startswith("./setup.sh") for s in phase_steps):
            # A run whose in-all line was not recorded: the sum of setup.sh's own steps.
            phase_steps.append(Step(phase, "./setup.sh, in all (sum of its steps)", sum(s.wall_s for s in top),
                                    sum(s.cpu_s for s in top), max(s.end for s in top)))
        steps += phase_steps
    for step in steps:
        annotate(step, samples)
    rows = [["phase", "step", "wall_s", "cpu_s", "cpu_per_wall", "machine_busy_cores", "load1"]]
    rows += [[s.phase, s.name, f"{s.wall_s:.1f}", f"{s.cpu_s:.1f}", f"{s.cpu_s / s.wall_s:.2f}" if s.wall_s else "",
              f"{s.busy_cores:.2f}", f"{s.load1:.2f}"] for s in steps]
    csv_path = RESULTS / "setup.csv"
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    with open(csv_path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)

    pointer = work / "clone" / "build" / "ns3.json"
    marker = json.loads(pointer.read_text()) if pointer.is_file() else {"options": {}}
    options = marker["options"]
    cores = os.cpu_count()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(min(s.end - s.wall_s for s in steps))) if steps else "?"
    compiler = subprocess.run(["c++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    lines = [
        "# Set-up benchmark: from empty caches, and a second clone",
        "",
        f"Machine: {cores} cores, {platform.machine()}, Python {platform.python_version()}, {compiler}; "
        f"started {started}; {jobs} compile jobs; run under `nice -n 19` beside other people's work.",
        f"ns-3 {marker.get('version')}, install `{Path(marker.get('prefix', '?')).name}`: modules "
        f"{', '.join(options.get('modules', []))} (+ dependencies), profile {options.get('profile')}, "
        f"-march=native {'on' if options.get('native') else 'off'}, unity build {marker.get('unity_build')} "
        f"({options.get('unity_batch')} files per unit), precompiled headers on.",
        "",
        "CPU is the user + system time of the step's own processes. *Machine busy* is how many of the",
        f"{cores} cores the whole machine (every process, ours and other people's) kept busy during the",
        "step (/proc/stat); where it is near the core count while our CPU / wall is well below it,",
        "other work slowed the step down and its CPU time is the figure to compare.",
        "When setup.sh makes the .venv it builds ns-3 in the background beside the venv and pip steps:",
        "ns-3's own lines (indented) then overlap those steps; 'wait for the ns-3 build' is the part of",
        "its wall time that they did not hide, and its CPU is the whole background build's.",
        "",
        "| phase | step | wall | CPU (user+sys) | CPU / wall | machine busy (cores) | load avg (1 min) |",
        "|---|---|---|---|---|---|---|",
    ]
    def num(value: float) -> str:
        return "n/a" if value != value else f"{value:.2f}"

    for s in steps:
        indent = "" if s.name.startswith(("./", *TOP_LEVEL)) else "&nbsp;&nbsp;"
        lines.append(f"| {s.phase} | {indent}{s.name} | {fmt_s(s.wall_s)} | {fmt_s(s.cpu_s)} | "
                     f"{num(s.cpu_s / s.wall_s if s.wall_s else float('nan'))} | {num(s.busy_cores)} | {num(s.load1)} |")
    if samples:
        first, last = (time.strftime("%H:%M", time.gmtime(samples[i][0])) for i in (0, -1))
        lines += ["", f"Machine samples cover {first}-{last} UTC; a step entirely outside shows n/a, "
                  "one partly inside is given the load of the covered part."]
    lines += [f"\nNote: {note}" for note in notes or []]
    test_log = work / "cold-test.log"
    if test_log.is_file():
        summary = [line.strip("= ") for line in test_log.read_text(errors="replace").splitlines()
                   if re.search(r"\d+ (passed|failed)", line)]
        lines += ["", f"Test suite of the cold clone: {summary[-1] if summary else 'no pytest summary (interrupted?)'}."]
    lines += ["", "The test suite on its own, serial against every core (pytest-xdist), with the load: "
              "[setup-tests.md](setup-tests.md)."]
    facts_path = work / "second-clone.json"
    if facts_path.is_file():
        facts = json.loads(facts_path.read_text())
        nothing = facts["ccache_misses"] == 0 and facts["wheels_built"] == 0 and not facts["ns3_built"]
        lines += ["", f"Second clone (same caches, its own new .venv and build/): ccache {facts['ccache_hits']} hits "
                  f"and {facts['ccache_misses']} misses (a miss is a compiler run), {facts['wheels_built']} wheels "
                  f"built by pip, ns-3 {'BUILT AGAIN' if facts['ns3_built'] else 'taken from the cache'}: "
                  f"{'nothing compiled' if nothing else 'SOMETHING WAS COMPILED'}."]
    else:
        lines += ["", "Second clone: not run."]
    write_report("setup", lines, command)
    print(f"(csv: {csv_path}; delete {work} when done)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workdir", required=True, type=Path,
                        help="scratch directory for the clones and the throw-away caches (new or empty)")
    parser.add_argument("--tests", action="store_true", help="also run ./vtopa test -q in the first clone")
    parser.add_argument("--jobs", type=int, default=os.cpu_count(), help="compile jobs (default: all cores)")
    parser.add_argument("--report-only", action="store_true",
                        help="only write the table from what an earlier (perhaps interrupted) run left in --workdir")
    parser.add_argument("--note", action="append", default=[], help="a note for the report (with --report-only)")
    parser.add_argument("--second-clone-only", action="store_true",
                        help="only the second-clone step, on the caches an earlier run left in --workdir")
    args = parser.parse_args()
    work = args.workdir.resolve()
    command = "nice -n 19 ./vtopa bench setup --workdir DIR" + (" --tests" if args.tests else "")
    env = dict(os.environ, VTOPA_CACHE=str(work / "cache"), CCACHE_DIR=str(work / "ccache"),
               PIP_CACHE_DIR=str(work / "pip-cache"))
    for key in ("VIRTUAL_ENV", "PYTHONPATH", "VTOPA_NS3_PREFIX", "VTOPA_SCENARIO"):
        env.pop(key, None)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if "/.venv/" not in p)
    if args.report_only:
        report(work, args.jobs, command, args.note)
        return 0
    if not args.second_clone_only:
        if work.exists() and any(work.iterdir()):
            raise SystemExit(f"bench setup: {work} is not empty; give a new or empty --workdir (caches must start empty)")
        work.mkdir(parents=True, exist_ok=True)
    sampler = MachineSampler(work / "machine.tsv")
    sampler.start()
    try:
        if not args.second_clone_only:
            copy_clone(work / "clone")
            setup_once("cold", work / "clone", env, work, args.jobs, args.tests)
        second_clone(work, env, args.jobs)
    finally:
        sampler.stop()
    report(work, args.jobs, command)
    return 0


if __name__ == "__main__":
    sys.exit(main())
