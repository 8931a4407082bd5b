"""Command line of the harness: ``python -m harness {build,simulate} ...``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .ns3_install import BuildError, ensure_ns3
from .project_build import build_scripts
from .simulate import SimulationError, format_result, run_simulation, run_with_progress


def _cmd_build(args: argparse.Namespace) -> int:
    try:
        prefix = ensure_ns3(args.ns3_source, args.jobs, args.rebuild, quiet=args.quiet)
        build_scripts(prefix, args.jobs, quiet=args.quiet)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    spec = Path(args.spec)
    if not spec.is_file():
        print(f"error: {spec}: no such run spec file", file=sys.stderr)
        return 2
    out = Path(args.output) if args.output else spec.with_name(spec.stem + ".result.json")
    try:
        result = (run_simulation(spec, out, timeout=args.timeout) if args.no_progress
                  else run_with_progress(spec, out, timeout=args.timeout))
    except SimulationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2 if exc.bad_spec else 1
    if not args.quiet:
        print(format_result(result))
    print(f"result written to {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./vtopa", description="VTOPA co-simulation harness")
    sub = parser.add_subparsers(dest="command", required=True)

    build = sub.add_parser("build", help="build ns-3 (cached) and the project's ns-3 code")
    build.add_argument("--ns3-source", help="an ns-3 tree or release tarball (default: $VTOPA_NS3_SOURCE, else Debian's ns3 source package)")
    build.add_argument("-j", "--jobs", type=int, help="parallel compile jobs (default: all cores)")
    build.add_argument("--rebuild", action="store_true", help="rebuild ns-3 even if cached")
    build.add_argument("--quiet", action="store_true", help="say nothing when everything is up to date")
    build.set_defaults(func=_cmd_build)

    simulate = sub.add_parser("simulate", help="run one ns-3 simulation of a run spec (vtopa-run/1)",
                              description="Simulate one UAV position and write a run result (vtopa-result/1).")
    simulate.add_argument("spec", help="the run spec file (vtopa-run/1)")
    simulate.add_argument("-o", "--output", help="the result file (default: SPEC with .result.json)")
    simulate.add_argument("--timeout", type=float, default=None, help="wall-time limit in seconds")
    simulate.add_argument("-q", "--quiet", action="store_true", help="do not print the per-UE table")
    simulate.add_argument("--no-progress", action="store_true",
                          help="no progress lines on stderr (by default a line every 5 s once a run "
                               "takes over 3 s)")
    simulate.set_defaults(func=_cmd_simulate)

    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
