"""``./vtopa cosim SPEC -o DIR [--compare static,replan,oracle-static]``.

With the ns3 backend each policy runs in its own process (``--jobs`` at a
time): one ns-3 simulation per process, so a policy's series does not depend
on what ran before it, and two policies use two cores.  With the model
backend everything runs here, in milliseconds per slot.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from harness.store import write_json_atomic

from .errors import CosimError
from .provenance import MANIFEST, check_output_dir, load_average, manifest, remove_stale
from .spec import POLICIES, load_spec

#: Exit status for a bad spec (as ./vtopa simulate).
EXIT_BAD_SPEC = 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="./vtopa cosim",
        description="Co-simulate a UAV that re-plans and flies while UEs move and demands change, "
                    "ns-3 in the loop (docs/cosim.md). Writes DIR/timeseries.csv, DIR/summary.json "
                    "and DIR/figures/.")
    p.add_argument("spec", help="the co-simulation spec (vtopa-cosim/1)")
    p.add_argument("-o", "--output", required=True, help="the output directory")
    p.add_argument("--compare", help="comma-separated policies to run on the same mobility and demands, "
                                     f"of: {', '.join(POLICIES)} (default: the spec's policy)")
    p.add_argument("--backend", choices=("ns3", "model"), help="override the spec's backend")
    p.add_argument("--jobs", type=int, default=None,
                   help="policies simulated at a time with ns3 (default: min(policies, cores))")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--force", action="store_true",
                   help="write into DIR even if it holds files that no co-simulation wrote")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    p.add_argument("--worker", help=argparse.SUPPRESS)
    p.add_argument("--worker-out", help=argparse.SUPPRESS)
    return p


def _worker(args: argparse.Namespace) -> int:
    """One policy in this process: the result as JSON into --worker-out."""
    from .loop import run_policy
    from .outputs import _json_safe

    cs = load_spec(args.spec)
    out = Path(args.worker_out)
    with tempfile.TemporaryDirectory(prefix="vtopa-cosim-") as work:
        res = run_policy(cs, args.worker, backend=args.backend or cs.backend, workdir=Path(work),
                         progress=None if args.quiet else sys.stderr)
    write_json_atomic(out, _json_safe(res))
    return 0


def _run_workers(args: argparse.Namespace, policies: list[str], work: Path) -> list[dict[str, Any]]:
    from harness.children import die_with_parent

    jobs = max(1, min(args.jobs or (os.cpu_count() or 1), len(policies)))
    pending = list(policies)
    running: dict[str, subprocess.Popen] = {}
    done: dict[str, dict[str, Any]] = {}
    while pending or running:
        while pending and len(running) < jobs:
            pol = pending.pop(0)
            cmd = [sys.executable, "-m", "harness.cosim", args.spec, "-o", str(args.output), "--worker", pol,
                   "--worker-out", str(work / f"{pol}.json")]
            if args.backend:
                cmd += ["--backend", args.backend]
            if args.quiet:
                cmd.append("--quiet")
            if not args.quiet:
                print(f"cosim: starting {pol} (ns-3 in its own process)", file=sys.stderr, flush=True)
            # stderr inherited: the worker's progress lines (prefixed by its policy) show live
            running[pol] = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, preexec_fn=die_with_parent())
        time.sleep(0.2)
        for pol, proc in list(running.items()):
            if proc.poll() is None:
                continue
            del running[pol]
            if proc.returncode != 0:
                for other in running.values():
                    other.kill()
                raise CosimError(f"policy {pol}: its process failed (exit status {proc.returncode}; "
                                 "its error is above)")
            done[pol] = json.loads((work / f"{pol}.json").read_text())
    return [done[p] for p in policies]


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.worker:
            return _worker(args)
        spec = Path(args.spec)
        if not spec.is_file():
            print(f"error: {spec}: no such co-simulation spec file", file=sys.stderr)
            return EXIT_BAD_SPEC
        cs = load_spec(spec)
        policies = [p.strip() for p in args.compare.split(",")] if args.compare else [cs.policy]
        for p in policies:
            if p not in POLICIES:
                print(f"error: --compare: unknown policy {p!r}; choose of {', '.join(POLICIES)}",
                      file=sys.stderr)
                return EXIT_BAD_SPEC
        if len(set(policies)) != len(policies):
            print("error: --compare: a policy is named twice", file=sys.stderr)
            return EXIT_BAD_SPEC
        if "python" in policies:  # the parent checks it: a broken controller must not cost ns-3 runs
            from .policies import python_controller_class

            python_controller_class(cs.controller, cs.base, cs.label)
        backend = args.backend or cs.backend
        out = Path(args.output)
        if not args.force:  # before anything runs: a refusal must not cost a simulation
            check_output_dir(out)
        t0, started, load0 = time.monotonic(), time.time(), load_average()
        if backend == "ns3":
            from harness.cli import ns3_missing

            problem = ns3_missing()
            if problem:
                print(problem, file=sys.stderr)
                return 1
            with tempfile.TemporaryDirectory(prefix="vtopa-cosim-") as work:
                runs = _run_workers(args, policies, Path(work))
        else:
            from .loop import run_policy

            runs = [run_policy(cs, p, backend="model", progress=None if args.quiet else sys.stderr)
                    for p in policies]
        from .outputs import write_outputs

        written = write_outputs(cs, runs, out, figures=not args.no_figures)
        doc = manifest(cs, spec, out, ["./vtopa", "cosim", *(sys.argv[1:] if argv is None else argv)],
                       policies, backend, started, time.monotonic() - t0, load0)
        write_json_atomic(out / MANIFEST, doc)
        remove_stale(out, [*written, out / MANIFEST])
    except CosimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_SPEC if not str(exc).startswith("policy ") else 1
    for r in runs:
        s = r["summary"]
        print(f"{s['policy']:<14} served {s['served_ue_seconds']:7.0f} UE-s of {s['demanding_ue_seconds']:.0f}, "
              f"mean aggregate {s['mean_aggregate_throughput_mbps']:7.1f} Mbit/s, Jain {s['jain_index_mean'] or 0:.3f}, "
              f"flight {s['flight_distance_m']:6.0f} m, controller {1e3 * s['controller_s_per_slot']['mean']:.1f} ms/slot")
    git = doc["git"]
    print(f"written to {out}/ (timeseries.csv, summary.json, figures/, manifest.json) in "
          f"{time.monotonic() - t0:.0f} s, from {(git['commit'] or 'no commit')[:10]}"
          f"{' with uncommitted changes' if git['dirty'] else ''}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
