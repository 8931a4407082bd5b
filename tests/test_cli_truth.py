"""The command lines say what they do: every option has help and every usage line
reads ./vtopa ...; ./vtopa simulate reports progress on long runs; a campaign
estimates its time before it starts and runs the longest runs first."""

from __future__ import annotations

import argparse
import importlib
import io
import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from simkit import REPO, building, scene, spec, write_json

#: Every argparse CLI of the project, and how to make it parse --help.
CLIS = {
    "run_experiments": lambda m: m.parse_args(["--help"]),
    "harness.__main__": lambda m: m.main(["--help"]),
    "optimizer.cli": lambda m: m.main(["--help"]),
    "vision.__main__": lambda m: m.main(["--help"]),
    "harness.calibrate": lambda m: m.main(["--help"]),
    "harness.export": lambda m: m.main(["--help"]),
}


def parsers_of(module: str, monkeypatch) -> list[argparse.ArgumentParser]:
    """The parsers a CLI builds, caught as it parses (the real parser objects)."""
    seen: list[argparse.ArgumentParser] = []

    def catch(self, args=None, namespace=None):
        seen.append(self)
        raise SystemExit(0)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", catch)
    with pytest.raises(SystemExit):
        CLIS[module](importlib.import_module(module))
    return seen


def every_parser(parser: argparse.ArgumentParser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from every_parser(sub)


@pytest.mark.parametrize("module", sorted(CLIS))
def test_every_option_has_help_and_usage_says_vtopa(module, monkeypatch):
    parsers = [p for top in parsers_of(module, monkeypatch) for p in every_parser(top)]
    assert parsers
    for parser in parsers:
        assert parser.format_usage().startswith("usage: ./vtopa "), parser.format_usage()
        for action in parser._actions:
            if not isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                assert action.help, f"{parser.prog}: {action.option_strings or action.dest} has no help"


@pytest.fixture(scope="module")
def tiny_scene():
    return scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
                 {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5), "UE3": (30, 10, 1.5)}, size=60.0, name="tiny")


@pytest.mark.ns3
def test_a_long_simulation_reports_progress(tiny_scene, tmp_path):
    from harness.simulate import run_with_progress

    path = write_json(tmp_path / "spec.json", spec(tiny_scene, (30, 30, 30), {"UE1": 50.0, "UE2": 50.0},
                                                   duration=1.5))
    stream = io.StringIO()
    started = time.monotonic()
    result = run_with_progress(path, tmp_path / "result.json", stream=stream, every_s=0.2, after_s=0.1)
    took = time.monotonic() - started
    lines = stream.getvalue().splitlines()
    # one line at after_s, then one per every_s: never a burst (it once printed thousands)
    assert len(lines) <= (took - 0.1) / 0.2 + 2, f"{len(lines)} progress lines in {took:.1f} s"
    assert lines and all(line.startswith("simulating (1.5 s simulated, 2 sending UEs): ") for line in lines)
    assert "s elapsed of about" in lines[0]
    assert json.loads((tmp_path / "result.json").read_text())["aggregate"] == result["aggregate"]
    # a run shorter than after_s prints nothing
    quiet = io.StringIO()
    run_with_progress(path, tmp_path / "again.json", stream=quiet, after_s=120)
    assert quiet.getvalue() == ""


def test_simulate_errors_pass_through_the_progress_thread(tmp_path):
    from harness.simulate import SimulationError, run_with_progress

    bad = write_json(tmp_path / "bad.json", {"format": "vtopa-run/1"})
    with pytest.raises(SimulationError):
        run_with_progress(bad, tmp_path / "out.json", stream=io.StringIO(), after_s=0.05, every_s=0.05)


@pytest.mark.ns3
def test_a_campaign_estimates_its_time_and_runs_the_longest_first(tiny_scene, tmp_path):
    (tmp_path / "tiny.json").write_text(json.dumps(tiny_scene))
    body = {"format": "vtopa-campaign/1", "name": "order", "scenes": ["tiny.json"],
            "demands": [{"UE1": 0.5}, {"UE1": 300.0, "UE2": 300.0, "UE3": 300.0}],
            "positions": [{"name": "fixed", "at": [30.0, 30.0, 30.0]}], "runs": 1,
            "duration_s": 0.5, "warmup_s": 0.3}
    path = tmp_path / "order.json"
    path.write_text(json.dumps(body))
    out = tmp_path / "out"

    def run(*extra: str) -> subprocess.CompletedProcess:
        proc = subprocess.run([sys.executable, str(REPO / "run_experiments.py"), "--no-progress", str(path),
                               "--out", str(out), "--jobs", "1", "--no-figures", *extra],
                              capture_output=True, text=True, cwd=REPO)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return proc

    first = run()
    assert "2 runs to execute on 1 workers; time estimate after the first run" in first.stdout, first.stdout
    assert "1 runs to execute on 1 workers: about" in first.stdout, first.stdout
    assert "(from the first run)" in first.stdout, first.stdout
    done = {}
    for p in (out / "specs").glob("*.json"):
        workload = json.loads(p.read_text())["metadata"]["workload"]
        done[workload] = (out / "runs" / p.name).stat().st_mtime_ns
    assert done["demands-2"] < done["demands-1"], "the heavier run (900 Mbit/s offered) goes first"
    second = run("--runs", "2", "--force")
    assert "runs to execute on 1 workers: about" in second.stdout, second.stdout
    assert "(from stored run times)" in second.stdout, second.stdout


def test_the_headline_table_concatenates_without_a_future_warning():
    """pandas deprecates concatenating all-NA columns (RLTOPA has no paper number in A)."""
    import warnings

    import pandas as pd

    from harness import aggregate, runner
    from harness.campaign import default_campaign
    from harness.plan import Plan

    runs = pd.read_csv(REPO / "results" / "paper-porto" / "tables" / "runs.csv")
    plan = Plan([], [], "-", list(default_campaign().positions))
    improvement = aggregate.improvement_tables(runs, [p.name for p in plan.positions if p.kind == "method"],
                                               n_boot=20)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        headline = runner._headline(plan, improvement)
    committed = pd.read_csv(REPO / "results" / "paper-porto" / "tables" / "headline.csv")
    assert list(headline.columns) == list(committed.columns) and len(headline) == len(committed)
    assert headline["paper_throughput_gain_pct"].notna().sum() == committed["paper_throughput_gain_pct"].notna().sum()
