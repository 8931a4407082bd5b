"""The campaign report's content, without a browser: made from a copy of the
committed campaign (and, with ns-3, at the end of a tiny real campaign)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from harness.report import after_campaign, read_campaign, rerun_command, write_report
from simkit import REPO, building, scene

PORTO = REPO / "results" / "paper-porto"


@pytest.fixture(scope="module")
def porto(tmp_path_factory) -> Path:
    """A copy of results/paper-porto without its report (and without the PDFs)."""
    out = tmp_path_factory.mktemp("porto") / "paper-porto"
    shutil.copytree(PORTO, out, ignore=shutil.ignore_patterns("report", "*.pdf"))
    write_report(out)
    return out


def html_files(report: Path) -> list[Path]:
    return sorted(report.rglob("*.html"))


def test_index_names_the_manifest_every_figure_and_table(porto):
    index = (porto / "report" / "index.html").read_text()
    manifest = json.loads((porto / "manifest.json").read_text())
    assert manifest["git"]["commit"] in index and manifest["ns3"]["version"] in index
    for figure in (porto / "figures").glob("*.png"):
        assert f'src="../figures/{figure.name}"' in index, figure.name
    for table in (porto / "tables").glob("*.csv"):
        assert f'href="tables/{table.stem}.html"' in index, table.name
        page = (porto / "report" / "tables" / f"{table.stem}.html").read_text()
        rows = len(pd.read_csv(table))
        assert page.count("<tr>") == rows + 1, table.name  # the header and one per row
    for invocation in manifest["invocations"]:
        assert invocation["started"] in index


def test_headline_stands_beside_the_papers_numbers(porto):
    index = (porto / "report" / "index.html").read_text()
    section = index[index.index('id="headline"'):index.index('id="figures"')]
    headline = pd.read_csv(porto / "tables" / "headline.csv")
    row = headline[(headline["workload"] == "A") & (headline["reference"] == "optimal")].iloc[0]
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", section)
    assert f"{row.up_to_throughput_gain_pct:+.1f}" in cells and "49" in cells and "50" in cells
    assert "VTOPA" in section and "RLTOPA" in section


def test_one_top_view_per_case_and_position_with_its_links(porto):
    runs = pd.read_csv(porto / "tables" / "runs.csv")
    groups = runs.groupby(["scene", "workload", "radio", "position"])
    views = sorted((porto / "report" / "positions").glob("*.svg"))
    assert len(views) == groups.ngroups
    (scene_, workload, radio, position), g = next(iter(groups))
    svg = (porto / "report" / "positions" / f"{scene_}-{workload}-radio{radio}-{position}.svg").read_text()
    result = json.loads((porto / "runs" / f"{g.key.iloc[0]}.json").read_text())
    nlos = sum(not u["los"] for u in result["ues"])
    links = re.findall(r'<line [^>]*stroke="#(?:1b7837|b2182b)"[^>]*>', svg)
    assert len(links) == len(result["ues"]) + 2          # one per UE, two in the legend
    assert sum("stroke-dasharray" in ln for ln in links) == nlos + 1
    assert svg.count("<polygon") == len(result["ues"]) * 0 + 3 + 2   # 3 buildings, UAV and legend stars


def test_a_page_per_run_with_spec_result_and_command(porto):
    keys = sorted(p.stem for p in (porto / "specs").glob("*.json"))
    pages = sorted(p.stem for p in (porto / "report" / "runs").glob("*.html"))
    assert pages == keys
    key = keys[0]
    page = (porto / "report" / "runs" / f"{key}.html").read_text()
    assert f"./vtopa simulate {(porto / 'specs' / f'{key}.json').resolve()} -o result.json" in page
    result = json.loads((porto / "runs" / f"{key}.json").read_text())
    assert f"{result['aggregate']['throughput_mbps']}" in page
    assert 'href="../../specs/' + key + '.json"' in page and 'href="../../runs/' + key + '.json"' in page


def test_the_command_is_relative_to_the_clone_inside_it():
    key = next(PORTO.glob("specs/*.json")).stem
    assert rerun_command(PORTO, key) == f"./vtopa simulate results/paper-porto/specs/{key}.json -o result.json"


def test_nothing_refers_outside_the_file_system(porto):
    for page in html_files(porto / "report"):
        text = page.read_text()
        refs = re.findall(r'(?:src|href)="([^"]*)"', text)
        assert refs or page.parent.name == "tables"
        assert not [r for r in refs if re.match(r"[a-z]+:", r)], page  # no scheme: http, https, //...
        assert "@import" not in text and "url(" not in text
        for ref in refs:
            target = ref.split("#")[0]
            if target:
                assert (page.parent / target).resolve().exists(), (page, ref)


def test_the_report_is_the_same_bytes_when_made_again(porto, tmp_path):
    again = tmp_path / "paper-porto"
    shutil.copytree(porto, again, ignore=shutil.ignore_patterns("report"))

    def made() -> dict[Path, bytes]:
        write_report(again)
        return {p.relative_to(again / "report"): p.read_bytes() for p in (again / "report").rglob("*")
                if p.is_file()}

    first = made()
    assert made() == first
    # Elsewhere, only the re-run commands (absolute paths outside the clone) differ.
    elsewhere = {p.relative_to(porto / "report"): p.read_bytes().replace(str(porto).encode(), str(again).encode())
                 for p in (porto / "report").rglob("*") if p.is_file()}
    assert elsewhere == first


def test_a_broken_spec_names_the_file_and_keeps_the_previous_report(porto, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(porto, broken)
    before = (broken / "report" / "index.html").read_bytes()
    bad = next((broken / "specs").glob("*.json"))
    bad.write_text('{"format": "vtopa-run/1", ')
    proc = subprocess.run([sys.executable, "-m", "harness.report", str(broken)], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 2 and str(bad) in proc.stderr and "JSON" in proc.stderr
    assert (broken / "report" / "index.html").read_bytes() == before
    assert not list(broken.glob(".report-*"))           # no temporary directory left


def test_not_a_campaign_directory_exits_2_naming_it(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "harness.report", str(tmp_path)], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 2 and str(tmp_path) in proc.stderr and "specs/" in proc.stderr
    help_ = subprocess.run([sys.executable, "-m", "harness.report", "--help"], cwd=REPO,
                           capture_output=True, text=True)
    assert help_.returncode == 0 and "./vtopa report" in help_.stdout


def test_a_report_failure_at_the_end_of_a_run_only_warns(tmp_path):
    said = []
    assert after_campaign(tmp_path, object(), said.append) is None
    assert said and said[0].startswith("warning: the HTML report was not written")


def test_a_tampered_result_is_shown_as_invalid_not_used(porto, tmp_path):
    copy = tmp_path / "tampered"
    shutil.copytree(porto, copy, ignore=shutil.ignore_patterns("report"))
    path = next((copy / "runs").glob("*.json"))
    data = json.loads(path.read_text())
    data["aggregate"]["throughput_mbps"] = 12345.0
    path.write_text(json.dumps(data))
    c = read_campaign(copy)
    assert c.runs[path.stem].result is None and "checksum" in c.runs[path.stem].problem
    assert path.exists()                                  # the report moves nothing


@pytest.mark.ns3
def test_a_campaign_run_ends_with_its_report(tmp_path):
    sc = scene([building("B1", [(20, 20), (35, 20), (35, 30), (20, 30)], 15.0)],
               {"UE1": (15, 25, 1.5), "UE2": (40, 35, 1.5)}, size=50.0, name="mini")
    (tmp_path / "mini.json").write_text(json.dumps(sc))
    (tmp_path / "cases.json").write_text(json.dumps(
        {"format": "vtopa-cases/1", "cases": {"T": {"demands_mbps": {"UE1": 5.0, "UE2": 5.0}}}}))
    (tmp_path / "mini-campaign.json").write_text(json.dumps(
        {"format": "vtopa-campaign/1", "name": "mini", "scenes": ["mini.json"], "cases": ["T"],
         "positions": ["optimal", "up"], "runs": 1, "duration_s": 1.2, "warmup_s": 1.0}))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, str(REPO / "run_experiments.py"), "--no-progress",
                           str(tmp_path / "mini-campaign.json"), "--out", str(out), "--jobs", "1"],
                          capture_output=True, text=True, cwd=REPO, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"report: {out / 'report' / 'index.html'}" in proc.stdout
    index = (out / "report" / "index.html").read_text()
    assert "Campaign mini" in index
    assert len(list((out / "report" / "positions").glob("*.svg"))) == 2
    assert len(list((out / "report" / "runs").glob("*.html"))) == len(list((out / "specs").glob("*.json"))) == 2


def test_a_failed_run_shows_its_message_and_stderr(porto, tmp_path):
    copy = tmp_path / "failed"
    shutil.copytree(porto, copy, ignore=shutil.ignore_patterns("report"))
    key = sorted(p.stem for p in (copy / "runs").glob("*.json"))[0]
    (copy / "runs" / f"{key}.json").unlink()
    (copy / "failures").mkdir()
    (copy / "failures" / f"{key}.json").write_text(json.dumps(
        {"key": key, "message": "exit status 1 (scenario crashed)", "stderr": "assert failed in run-spec.cc"}))
    write_report(copy)
    page = (copy / "report" / "runs" / f"{key}.html").read_text()
    assert "exit status 1 (scenario crashed)" in page and "assert failed in run-spec.cc" in page
    index = (copy / "report" / "index.html").read_text()
    table = index[index.index('<table class="sortable" id="runs">'):]
    row = next(r for r in table.split("<tr>") if f"runs/{key}.html" in r)
    assert ">failed<" in row


def test_a_spec_that_is_not_an_object_names_the_file(porto, tmp_path):
    copy = tmp_path / "odd"
    shutil.copytree(porto, copy, ignore=shutil.ignore_patterns("report"))
    bad = next((copy / "specs").glob("*.json"))
    bad.write_text("[1, 2, 3]\n")
    proc = subprocess.run([sys.executable, "-m", "harness.report", str(copy)], cwd=REPO,
                          capture_output=True, text=True)
    assert proc.returncode == 2 and str(bad) in proc.stderr and "not a run spec" in proc.stderr
