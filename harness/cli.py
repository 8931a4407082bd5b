"""The ``vtopa`` console command of a pip-installed project: the Python side
of the ``./vtopa`` script (run, simulate, optimize, vision, calibrate, export,
report).  ns-3 and the scenario program are not Python packages: ``./setup.sh``
in a clone builds them, and a command that needs them says so.
"""

from __future__ import annotations

import sys
from typing import Callable

USAGE = """\
usage: vtopa COMMAND [ARGS]   (vtopa COMMAND --help for a command's options)

  run [CAMPAIGN] [--quick]    a campaign of ns-3 runs (run_experiments.py) -> results/<name>/
  simulate SPEC [-o RESULT]   one ns-3 run of a run spec
  cosim SPEC -o DIR           co-simulation in time: moving UEs, a UAV that re-plans, ns-3 in the loop
  optimize SCENE ...          the VTOPA optimiser
  vision ...                  images -> scene
  calibrate [-o FILE]         measure the airtime model's constants on ns-3
  export DIR --format F       a campaign's results as csv, parquet or netcdf
  report DIR                  a campaign's HTML report in DIR/report/
  help                        this text

ns-3 is built by ./setup.sh in a clone of the project (pip does not build it);
the Python API: import harness; harness.load(DIR) (docs/api.md).
"""

#: Commands that run the ns-3 scenario program.
NEEDS_NS3 = {"run", "simulate", "calibrate"}  # cosim checks itself: its model backend needs no ns-3


def _run(argv: list[str]) -> int:
    import run_experiments

    return run_experiments.main(argv)


def _harness(cmd: str) -> Callable[[list[str]], int]:
    def call(argv: list[str]) -> int:
        from .__main__ import main

        return main([cmd, *argv])
    return call


def _module(name: str) -> Callable[[list[str]], int]:
    def call(argv: list[str]) -> int:
        import importlib

        return importlib.import_module(name).main(argv)
    return call


COMMANDS: dict[str, Callable[[list[str]], int]] = {
    "run": _run,
    "simulate": _harness("simulate"),
    "build": _harness("build"),
    "optimize": _module("optimizer.cli"),
    "optimise": _module("optimizer.cli"),
    "vision": _module("vision.__main__"),
    "calibrate": _module("harness.calibrate"),
    "cosim": _module("harness.cosim.cli"),
    "export": _module("harness.export"),
    "report": _module("harness.report"),
}


def ns3_missing() -> str | None:
    """Why the scenario program cannot run (not built), or None."""
    from .project_build import scenario_binary

    binary = scenario_binary()
    if binary.is_file():
        return None
    return (f"vtopa: ns-3 and the scenario program are not built ({binary} is missing).\n"
            "They are set up by ./setup.sh in a clone of the project (git clone ...; cd vtopa; "
            "./setup.sh; pip install -e .), or point VTOPA_SCENARIO at a built vtopa-scenario.")


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    cmd = args.pop(0) if args else "help"
    if cmd in ("help", "-h", "--help"):
        print(USAGE, end="")
        return 0
    if cmd not in COMMANDS:
        print(f"vtopa: unknown command {cmd!r} (see vtopa help)", file=sys.stderr)
        return 2
    if cmd in NEEDS_NS3 and not {"-h", "--help"} & set(args):
        problem = ns3_missing()
        if problem:
            print(problem, file=sys.stderr)
            return 1
    try:
        return int(COMMANDS[cmd](args) or 0)
    except ModuleNotFoundError as exc:
        if exc.name == "harness.report":
            print("vtopa report: harness.report is not part of this installation", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
