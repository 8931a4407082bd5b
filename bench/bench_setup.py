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
start: set-up plus the test suite).  Then a second clone (WORKDIR/clone2)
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
    """Samples /proc/stat (busy jiffies of every process) and /proc/loadavg
    every few seconds, so each step can be given the machine's load."""

    def __init__(self, interval: float = 5.0) -> None:
        super().__init__(daemon=True)
        self.interval = interval
        self.samples: list[tuple[float, float, float]] = []  # (time, busy seconds so far, load1)
        self._stop = threading.Event()

    @staticmethod
    def _busy_seconds() -> float:
        fields = [int(x) for x in Path("/proc/stat").read_text().splitlines()[0].split()[1:]]
        idle = fields[3] + fields[4]  # idle + iowait
        return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")

    def sample(self) -> None:
        load1 = float(Path("/proc/loadavg").read_text().split()[0])
        self.samples.append((time.time(), self._busy_seconds(), load1))

    def run(self) -> None:
        while not self._stop.is_set():
            self.sample()
            self._stop.wait(self.interval)

    def stop(self) -> None:
        self._stop.set()
        self.join()
        self.sample()

    def annotate(self, step: Step) -> None:
        """Mean busy cores (all processes) and the mean load1 during the step."""
        start = step.end - step.wall_s
        inside = [s for s in self.samples if start - self.interval <= s[0] <= step.end + self.interval]
        if len(inside) >= 2 and inside[-1][0] > inside[0][0]:
            step.busy_cores = (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0])
            step.load1 = sum(s[2] for s in inside) / len(inside)


def copy_clone(dest: Path) -> None:
    """This clone's tracked files (as they are in the working tree) into ``dest``."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    for name in files.decode().split("\0"):
        if not name:
            continue
        source, target = REPO / name, dest / name
        if source.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target)


def children_cpu() -> float:
    """User + system CPU seconds of this process's finished children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_timed(phase: str, name: str, cmd: list[str], cwd: Path, env: dict, log: Path) -> tuple[Step, str]:
    """Run ``cmd`` (output to ``log`` and echoed), return its Step and output."""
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


def setup_once(phase: str, clone: Path, env: dict, work: Path, jobs: int, with_tests: bool) -> tuple[list[Step], str]:
    """./setup.sh (and optionally the tests) in ``clone``; the steps it recorded."""
    times = work / f"{phase}.times"
    times.unlink(missing_ok=True)
    env = dict(env, VTOPA_SETUP_TIMES=str(times))
    total, output = run_timed(phase, "./setup.sh, in all", ["./setup.sh", "--jobs", str(jobs)], clone, env, work / f"{phase}-setup.log")
    steps = read_times(times, phase) + [total]
    if with_tests:
        test, test_out = run_timed(phase, "./vtopa test -q", ["./vtopa", "test", "-q"], clone, env, work / f"{phase}-test.log")
        summary = [line for line in test_out.splitlines() if re.search(r"\d+ passed|failed|error", line)]
        test.name += f" ({summary[-1].strip('= ') if summary else 'no summary'})"
        steps.append(test)
    return steps, output


def fmt_s(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 90 else f"{seconds:.1f} s"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workdir", required=True, type=Path,
                        help="scratch directory for the clones and the throw-away caches (must not exist or be empty)")
    parser.add_argument("--tests", action="store_true", help="also run ./vtopa test -q in the first clone")
    parser.add_argument("--jobs", type=int, default=os.cpu_count(), help="compile jobs (default: all cores)")
    args = parser.parse_args()
    work = args.workdir.resolve()
    if work.exists() and any(work.iterdir()):
        raise SystemExit(f"bench setup: {work} is not empty; give a new or empty --workdir (caches must start empty)")
    work.mkdir(parents=True, exist_ok=True)
    cache = work / "cache"
    env = dict(os.environ, VTOPA_CACHE=str(cache), CCACHE_DIR=str(work / "ccache"),
               PIP_CACHE_DIR=str(work / "pip-cache"))
    for key in ("VIRTUAL_ENV", "PYTHONPATH", "VTOPA_NS3_PREFIX", "VTOPA_SCENARIO"):
        env.pop(key, None)
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep) if "/.venv/" not in p)

    sampler = MachineSampler()
    sampler.start()
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    cold_clone, warm_clone = work / "clone", work / "clone2"
    copy_clone(cold_clone)
    cold, _ = setup_once("cold", cold_clone, env, work, args.jobs, args.tests)

    copy_clone(warm_clone)
    before = ccache_stats(env)
    warm, warm_out = setup_once("second clone", warm_clone, env, work, args.jobs, False)
    after = ccache_stats(env)
    sampler.stop()
    for step in cold + warm:
        sampler.annotate(step)

    misses = after["cache_miss"] - before["cache_miss"]
    hits = sum(after[k] - before[k] for k in ("direct_cache_hit", "preprocessed_cache_hit"))
    wheel_builds = len(re.findall(r"compiling .* into a wheel|Building wheel", warm_out))
    ns3_built = "building into" in warm_out
    marker = json.loads((cold_clone / "build" / "ns3.json").read_text())

    rows = [
        ["phase", "step", "wall_s", "cpu_s", "cpu_per_wall", "machine_busy_cores", "load1"],
        *[[s.phase, s.name, f"{s.wall_s:.1f}", f"{s.cpu_s:.1f}", f"{s.cpu_s / s.wall_s:.2f}" if s.wall_s else "",
           f"{s.busy_cores:.2f}", f"{s.load1:.2f}"] for s in cold + warm],
    ]
    csv_path = RESULTS / "setup.csv"
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    with open(csv_path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)

    cores = os.cpu_count()
    lines = [
        "# Set-up benchmark: from empty caches, and a second clone",
        "",
        f"Machine: {cores} cores, {platform.machine()}, Python {platform.python_version()}, "
        f"{subprocess.run(['c++', '--version'], capture_output=True, text=True).stdout.splitlines()[0]}; "
        f"started {started}; {args.jobs} compile jobs; run under `nice -n {os.nice(0)}`.",
        f"ns-3 {marker.get('version')}, install `{Path(marker['prefix']).name}`: modules "
        f"{', '.join(marker['options']['modules'])} (+ dependencies), profile {marker['options']['profile']}, "
        f"native {marker['options']['native']}, unity build {marker.get('unity_build')} "
        f"(batch {marker['options'].get('unity_batch')}), precompiled headers on.",
        "",
        "CPU is the user + system time of the step's own processes; *machine busy* is how many of the",
        f"{cores} cores the whole machine (every process, ours and other people's) kept busy during the",
        "step, from /proc/stat: where it is near the core count while our CPU/wall is lower, other work",
        "slowed the step down, and the CPU time is the better figure to compare.",
        "",
        "| phase | step | wall | CPU (user+sys) | CPU / wall | machine busy (cores) | load avg (1 min) |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in cold + warm:
        indent = "" if s.name.startswith("./") or s.name.startswith("ns-3 and") else "&nbsp;&nbsp;"
        lines.append(f"| {s.phase} | {indent}{s.name} | {fmt_s(s.wall_s)} | {fmt_s(s.cpu_s)} | "
                     f"{s.cpu_s / s.wall_s:.2f} | {s.busy_cores:.2f} | {s.load1:.2f} |")
    lines += [
        "",
        f"Second clone (same caches, new .venv and build/): ccache {hits} hits and {misses} misses "
        f"(a miss is a compiler run), {wheel_builds} wheels built by pip, ns-3 "
        f"{'BUILT AGAIN' if ns3_built else 'taken from the cache'}: "
        f"{'nothing compiled' if misses == 0 and wheel_builds == 0 and not ns3_built else 'SOMETHING WAS COMPILED'}.",
    ]
    write_report("setup", lines, "nice -n 19 ./vtopa bench setup --workdir DIR" + (" --tests" if args.tests else ""))
    print(f"(csv: {csv_path}; delete {work} when done)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
