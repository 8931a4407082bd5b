"""Never write over other results: an override of what a campaign runs goes to its
own default directory, and a directory holding another campaign is refused
without --force.  Real campaigns of one or two 0.5 s ns-3 runs (0.3 s warm-up), without
figures (--no-figures: these tests check which directory is written and when, the figures
are test_campaign_run.py's)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from run_experiments import override_suffix, parse_args, resolve_campaign
from simkit import REPO, building, scene


def snapshot(root: Path) -> dict[str, int]:
    """Every file under root with its modification time: what "untouched" means."""
    return {str(p.relative_to(root)): p.stat().st_mtime_ns for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory):
    root = tmp_path_factory.mktemp("outdir")
    sc = scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
               {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5)}, size=60.0, name="tiny")
    (root / "tiny.json").write_text(json.dumps(sc))

    def make(name: str = "outdir", **extra) -> Path:
        body = {"format": "vtopa-campaign/1", "name": name, "scenes": ["tiny.json"], "mcs": [[0, 1]],
                "positions": ["optimal"], "runs": 1, "duration_s": 0.5, "warmup_s": 0.3}
        body.update(extra)
        path = root / f"{name}-{len(extra)}-{abs(hash(json.dumps(extra, sort_keys=True))) % 10**6}.json"
        path.write_text(json.dumps(body))
        return path

    return make


def run_cli(*args: str, results: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if results is not None:
        env["VTOPA_RESULTS"] = str(results)
    return subprocess.run([sys.executable, str(REPO / "run_experiments.py"), "--no-progress", "--no-figures", *args],
                          capture_output=True, text=True, cwd=REPO, env=env)


@pytest.mark.parametrize("flags, name", [
    ([], "paper-porto"),
    (["--runs", "2"], "paper-porto"),                      # the campaign's own value: no change
    (["--runs", "1", "--duration", "1.5"], "paper-porto-runs1-dur1.5"),
    (["--quick"], "paper-porto-quick"),
    (["--quick", "--runs", "1"], "paper-porto-quick-runs1"),
    (["--warmup", "0.5"], "paper-porto-warm0.5"),
    (["--cases", "A,C"], "paper-porto-cases-A+C"),
    (["--mcs", "0,0,1,1,0,0,2,2"], "paper-porto-mcs-00110022"),
    (["--demands", "20,20,0,5.5,-,10,10,10"], "paper-porto-demands-20-20-0-5.5-0-10-10-10"),
    (["--positions", "optimal,up"], "paper-porto-pos-optimal+up"),
    (["--name", "mine", "--runs", "1"], "mine"),             # a name the user gives is kept
    ([str(REPO / "campaigns" / "paper-porto.yaml"), "--runs", "1"], "paper-porto-runs1"),
])
def test_an_override_names_its_own_directory(flags, name):
    assert resolve_campaign(parse_args(flags)).name == name


def test_a_long_suffix_stays_a_valid_unique_name():
    from harness.campaign import default_campaign

    base = default_campaign()
    a = resolve_campaign(parse_args(["--positions", ",".join(["optimal"] + [f"left,right,front,back,up"]),
                                     "--demands", ",".join(["123.456"] * 8)]))
    b = resolve_campaign(parse_args(["--positions", "optimal,left,right,front,back,up",
                                     "--demands", ",".join(["123.457"] * 8)]))
    assert len(a.name) <= 100 and len(b.name) <= 100 and a.name != b.name
    assert override_suffix(base, base) == ""


@pytest.mark.ns3
def test_overrides_never_touch_the_campaigns_results(campaign_file, tmp_path):
    results = tmp_path / "results"
    path = campaign_file()
    first = run_cli(str(path), results=results)
    assert first.returncode == 0, first.stdout + first.stderr
    own = results / "outdir"
    assert len(list((own / "runs").glob("*.json"))) == 1
    before = snapshot(own)
    override = run_cli(str(path), "--duration", "0.4", results=results)
    assert override.returncode == 0, override.stdout + override.stderr
    assert snapshot(own) == before, "an override wrote into the campaign's results"
    other = results / "outdir-dur0.4"
    assert str(other) in override.stdout
    manifest = json.loads((other / "manifest.json").read_text())
    assert manifest["campaign"]["duration_s"] == 0.4 and manifest["runs_executed"] == 1


@pytest.mark.ns3
def test_another_campaigns_directory_is_refused_unless_forced(campaign_file, tmp_path):
    out = tmp_path / "shared"
    path = campaign_file()
    assert run_cli(str(path), "--out", str(out)).returncode == 0
    before = snapshot(out)
    # The same name, other content: refused (identity is the content, not the name).
    renamed = campaign_file(positions=[{"name": "optimal", "at": [30.0, 30.0, 40.0]}])
    for args in ([str(path), "--runs", "2"], [str(renamed)]):
        proc = run_cli(*args, "--out", str(out))
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert "--out" in proc.stderr and "--force" in proc.stderr and str(out) in proc.stderr
        assert "another campaign" in proc.stderr
        assert snapshot(out) == before, f"a refused run changed {out}"
    assert "differs in positions" in proc.stderr, proc.stderr
    # The same campaign again (another file, another description) is welcome.
    same = campaign_file(description="the same runs, described")
    again = run_cli(str(same), "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert "1 reused, 0 executed" in again.stdout
    forced = run_cli(str(path), "--runs", "2", "--out", str(out), "--force")
    assert forced.returncode == 0, forced.stdout + forced.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["campaign"]["runs"] == 2 and manifest["runs_reused"] == 1 and manifest["runs_executed"] == 1


@pytest.mark.ns3
def test_an_edited_scene_is_another_campaign(campaign_file, tmp_path):
    """Same file names, same fields: a scene changed in place still changes the runs."""
    out = tmp_path / "edited"
    path = campaign_file(name="edited")
    assert run_cli(str(path), "--out", str(out)).returncode == 0
    scene_file = path.parent / "tiny.json"
    original = scene_file.read_text()
    try:
        doc = json.loads(original)
        doc["ues"][1]["position"] = [41.0, 35.0, 1.5]
        scene_file.write_text(json.dumps(doc))
        proc = run_cli(str(path), "--out", str(out))
    finally:
        scene_file.write_text(original)
    assert proc.returncode == 2 and "scene contents" in proc.stderr, proc.stderr
