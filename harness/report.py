"""A campaign's static HTML report, ``<out>/report/``: the campaign and its
manifest, the headline beside the paper's numbers, every figure and table
(sortable), a top view per case and position, and a page per run with its
spec, its result and the command that re-runs it.

The report is read from the file system as it is (``file://``): the CSS and
the sort script are inline, figures are referenced by relative path
(``../figures/``), and nothing is fetched from a network.  It is built from
what the store holds (specs/, runs/, failures/, tables/, figures/), so it can
be made again at any time without re-running anything::

    ./vtopa report results/paper-porto
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shutil
import statistics
import sys
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence
from urllib.parse import quote

from scenes.names import slug

from .aggregate import PAPER_BY_REFERENCE
from .atomic import current_umask
from .campaign import CampaignError
from .ns3_install import REPO_ROOT
from .plotstyle import LABELS, plural
from .store import CHECKSUM_FIELD, result_problem
from .topview import top_view_svg

REPORT_DIR = "report"
#: Tables shown in full on the index page as well as on their own page.
INDEX_TABLES = ("headline", "summary")

CSS = """
body{font-family:sans-serif;margin:0 auto;max-width:1200px;padding:0 1em 3em;color:#222;line-height:1.4}
nav{position:sticky;top:0;background:#fff;border-bottom:1px solid #ccc;padding:.4em 0;z-index:2}
nav a{margin-right:1em}
[id]{scroll-margin-top:2.6em}
h1{font-size:1.5em}h2{border-bottom:1px solid #ddd;margin-top:2em}
table{border-collapse:collapse;font-size:.82em;margin:.5em 0}
th,td{border:1px solid #ccc;padding:2px 6px;vertical-align:top}
th,td.t{text-align:left}td{text-align:right;font-variant-numeric:tabular-nums}
table.sortable th{cursor:pointer;background:#f0f0f0;position:relative;padding-right:14px}
table.sortable th[aria-sort=ascending]::after{content:"\\25B2";position:absolute;right:2px;font-size:.7em}
table.sortable th[aria-sort=descending]::after{content:"\\25BC";position:absolute;right:2px;font-size:.7em}
.scroll{overflow-x:auto}
.grid{display:flex;flex-wrap:wrap;gap:1em}
figure{margin:0;border:1px solid #ddd;padding:.4em;background:#fff}
figure img{max-width:100%;height:auto}
figure.fig img{width:560px}figure.fig.wide img{width:1140px}
figcaption{font-size:.8em;color:#444;max-width:560px}
code,pre{background:#f6f6f6;font-size:.85em}pre{padding:.5em;overflow-x:auto}
.warn{color:#a00}.muted{color:#666;font-size:.85em}
"""

#: Click a header to sort by that column; again to reverse.  Numbers sort as
#: numbers (by the cell's data-v when it has one), empty cells last.
SORT_JS = """
(function(){
function key(row,i){var c=row.cells[i];if(!c)return '';var v=c.getAttribute('data-v');return v===null?c.textContent.trim():v;}
function isnum(v){return v!==''&&isFinite(Number(v));}
function sortBy(table,th,i){
  var asc=th.getAttribute('aria-sort')!=='ascending';
  Array.prototype.forEach.call(table.tHead.rows[0].cells,function(h){h.removeAttribute('aria-sort');});
  th.setAttribute('aria-sort',asc?'ascending':'descending');
  var body=table.tBodies[0],rows=Array.prototype.slice.call(body.rows);
  var num=rows.every(function(r){var v=key(r,i);return v===''||isnum(v);});
  rows.sort(function(a,b){
    var x=key(a,i),y=key(b,i);
    if(x===''||y==='')return (x==='')-(y==='');
    var d=num?Number(x)-Number(y):(x<y?-1:x>y?1:0);
    return asc?d:-d;});
  rows.forEach(function(r){body.appendChild(r);});
}
Array.prototype.forEach.call(document.querySelectorAll('table.sortable'),function(t){
  Array.prototype.forEach.call(t.tHead.rows[0].cells,function(th,i){
    th.tabIndex=0;th.title='sort by this column';
    th.addEventListener('click',function(){sortBy(t,th,i);});
    th.addEventListener('keydown',function(e){if(e.key==='Enter')sortBy(t,th,i);});});});
})();
"""


class ReportError(CampaignError):
    """The directory cannot be reported on; the message names the path and the fix."""


@dataclass
class Run:
    """One stored run: its spec, its result (None if absent or invalid) and
    every campaign label (scene, workload, radio, position, run) that names it."""

    key: str
    spec: dict[str, Any]
    result: dict[str, Any] | None = None
    problem: str | None = None
    failure: dict[str, Any] | None = None
    labels: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class StoredCampaign:
    """What the report shows, read from a campaign directory."""

    root: Path
    name: str
    campaign: dict[str, Any]
    manifest: dict[str, Any]
    runs: dict[str, Run]
    tables: dict[str, tuple[list[str], list[list[str]]]]
    figures: list[Path]
    #: (scene, workload, radio) -> position -> run keys, in campaign order.
    cases: dict[tuple[str, str, str], dict[str, list[str]]]


# -- reading -------------------------------------------------------------------

def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: not readable JSON ({exc}); restore it from git or run the "
                          "campaign again") from exc


def _csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    return (rows[0], rows[1:]) if rows else ([], [])


def _labels_from_runs_csv(tables: dict[str, tuple[list[str], list[list[str]]]]) -> dict[str, list[dict]]:
    """key -> the labels of every row of tables/runs.csv that names it (a run the
    campaign plans at two positions, e.g. VTOPA's under two models, has two)."""
    if "runs" not in tables:
        return {}
    header, rows = tables["runs"]
    wanted = [c for c in ("scene", "workload", "radio", "position", "run") if c in header]
    if "key" not in header or len(wanted) < 5:
        return {}
    i = {c: header.index(c) for c in ("key", *wanted)}
    out: dict[str, list[dict]] = defaultdict(list)
    for row in rows:
        if len(row) >= len(header):  # a ragged (hand-edited) row names nothing
            out[row[i["key"]]].append({c: row[i[c]] for c in wanted})
    return out


def _label_from_spec(spec: dict[str, Any]) -> dict[str, Any]:
    meta = spec.get("metadata") if isinstance(spec.get("metadata"), dict) else {}
    scene = spec.get("scene") if isinstance(spec.get("scene"), dict) else {}
    return {"scene": str(meta.get("scene", scene.get("name", "?"))),
            "workload": str(meta.get("workload", "?")), "radio": str(meta.get("radio", 0)),
            "position": str(meta.get("position", "?")), "run": str(spec.get("run", "?"))}


def read_campaign(out_dir: str | Path) -> StoredCampaign:
    """Everything the report shows, from ``out_dir`` as a campaign left it; a
    ReportError if it is not a campaign directory."""
    root = Path(out_dir)
    if not root.is_dir():
        raise ReportError(f"{root}: no such directory; give the output directory of a campaign "
                          "(the --out of ./vtopa run, e.g. results/paper-porto)")
    if not (root / "specs").is_dir():
        raise ReportError(f"{root}: not a campaign directory (it has no specs/); give the output "
                          "directory of a campaign, e.g. results/paper-porto")
    campaign = _json(root / "campaign.json") if (root / "campaign.json").is_file() else {}
    manifest = _json(root / "manifest.json") if (root / "manifest.json").is_file() else {}
    tables = {p.stem: _csv(p) for p in sorted((root / "tables").glob("*.csv"))}
    labels = _labels_from_runs_csv(tables)
    runs: dict[str, Run] = {}
    for path in sorted((root / "specs").glob("*.json")):
        key = path.stem
        spec = _json(path)
        if not isinstance(spec, dict):
            raise ReportError(f"{path}: not a run spec (a JSON object, vtopa-run/1); restore it from git "
                              "or run the campaign again")
        run = Run(key, spec)
        rpath = root / "runs" / f"{key}.json"
        if rpath.exists():
            run.problem = result_problem(key, rpath)
            if run.problem is None:
                run.result = {k: v for k, v in _json(rpath).items() if k != CHECKSUM_FIELD}
        fpath = root / "failures" / f"{key}.json"
        if fpath.is_file():
            try:
                run.failure = _json(fpath)
            except ReportError as exc:
                run.problem = str(exc)
        run.labels = labels.get(key) or [_label_from_spec(run.spec)]
        runs[key] = run
    cases: dict[tuple[str, str, str], dict[str, list[str]]] = {}
    for run in runs.values():
        for lab in run.labels:
            case = cases.setdefault((lab["scene"], lab["workload"], lab["radio"]), {})
            case.setdefault(lab["position"], []).append(run.key)
    if "runs" in tables:  # the campaign's order of cases and positions, as the tables give it
        order = {}
        header, rows = tables["runs"]
        if {"scene", "workload", "radio", "position"} <= set(header):
            idx = [header.index(c) for c in ("scene", "workload", "radio", "position")]
            for row in rows:
                order.setdefault(tuple(row[i] for i in idx), len(order))
        cases = {c: dict(sorted(p.items(), key=lambda kv: order.get((*c, kv[0]), math.inf)))
                 for c, p in sorted(cases.items(), key=lambda kv: min(
                     [order.get((*kv[0], pos), math.inf) for pos in kv[1]] or [math.inf]))}
    figures = sorted((root / "figures").glob("*.png"))
    name = str(campaign.get("name") or manifest.get("campaign", {}).get("name") or root.name)
    return StoredCampaign(root, name, campaign, manifest, runs, tables, figures, cases)


# -- HTML helpers --------------------------------------------------------------

def _page(title: str, body: Iterable[str], nav: Sequence[tuple[str, str]] = ()) -> str:
    links = "".join(f'<a href="{escape(h)}">{escape(t)}</a>' for h, t in nav)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{CSS}</style></head><body>"
            + (f"<nav>{links}</nav>" if links else "") + "\n".join(body)
            + f"<script>{SORT_JS}</script></body></html>\n")


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _cell(value: Any) -> str:
    """A table cell: numbers right-aligned with ~4 significant digits shown and
    the full value kept in data-v for sorting; empty and NaN as "-"."""
    text = "" if value is None else str(value)
    v = _number(text)
    if v is None:
        if text.lower() in ("", "nan", "none"):
            return '<td data-v="">-</td>'
        return f"<td class=t>{escape(text)}</td>"
    if len(text) <= 7 and "e" not in text.lower():
        shown = text   # already short (16.0, +2.3, 1276927): as the table has it
    elif abs(v) >= 1e4:
        shown = f"{v:.0f}"
    else:
        shown = f"{v:.4g}"
    sort_key = f"{v:.6g}"   # enough to sort by; the CSV keeps every digit
    keep = "" if sort_key == shown else f' data-v="{sort_key}"'
    return f"<td{keep}>{escape(shown)}</td>"


def _table(header: Sequence[str], rows: Iterable[Sequence[Any]], table_id: str = "",
           raw_html: Sequence[int] = ()) -> str:
    """A sortable table; columns whose index is in raw_html hold ready HTML."""
    head = "".join(f"<th>{escape(str(h))}</th>" for h in header)
    body = []
    for row in rows:
        cells = [f"<td class=t>{v}</td>" if i in raw_html else _cell(v) for i, v in enumerate(row)]
        body.append("<tr>" + "".join(cells) + "</tr>")
    ident = f' id="{escape(table_id)}"' if table_id else ""
    return (f'<div class="scroll"><table class="sortable"{ident}><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>")


def _kv(pairs: Iterable[tuple[str, Any]]) -> str:
    rows = "".join(f"<tr><th>{escape(k)}</th><td class=t>{v}</td></tr>" for k, v in pairs)
    return f"<table>{rows}</table>"


def _href(*parts: str) -> str:
    return "/".join(quote(p) for p in parts)


def _case_name(case: tuple[str, str, str], several_radios: bool) -> str:
    scene, workload, radio = case
    return f"{scene}, use case {workload}" + (f", radio variant {radio}" if several_radios else "")


def _view_file(case: tuple[str, str, str], position: str) -> str:
    return slug(f"{case[0]}-{case[1]}-radio{case[2]}-{position}") + ".svg"


def shown_path(path: Path) -> str:
    """A path as a command run from the clone's root takes it: relative to the
    clone when inside it, else absolute."""
    path = Path(path).resolve()
    try:
        return path.relative_to(REPO_ROOT.resolve()).as_posix()
    except ValueError:
        return path.as_posix()


def rerun_command(root: Path, key: str) -> str:
    """The command that runs this one spec again, from the clone's root."""
    return f"./vtopa simulate {shown_path(root / 'specs' / f'{key}.json')} -o result.json"


# -- sections of the index -----------------------------------------------------

def _names(items: Any) -> list[str]:
    """The names of a campaign's workloads or positions (dicts with a name, or plain names)."""
    return [str(i.get("name", i)) if isinstance(i, dict) else str(i) for i in (items or [])]


def _manifest_section(c: StoredCampaign) -> list[str]:
    m, camp = c.manifest, c.campaign or c.manifest.get("campaign", {})
    git, ns3 = m.get("git", {}), m.get("ns3", {})
    valid = sum(r.result is not None for r in c.runs.values())
    dirty = git.get("dirty")
    facts = [("campaign", escape(c.name)),
             ("commit", f"<code>{escape(str(git.get('commit')))}</code>"),
             ("working tree", "unknown" if dirty is None else
              ('<span class="warn">dirty: ' + escape(", ".join(git.get("changed", []))) + "</span>")
              if dirty else "clean"),
             ("ns-3", escape(f"{ns3.get('version')} (cache key {ns3.get('key')})")),
             ("simulator id", escape(str(m.get("simulator_id")))),
             ("runs", escape(f"{len(c.runs)} specs, {valid} valid results, "
                             f"{sum(r.failure is not None for r in c.runs.values())} failures; manifest: "
                             f"{m.get('runs_total')} total, {m.get('runs_executed')} executed, "
                             f"{m.get('runs_reused')} reused, {m.get('runs_failed')} failed")),
             ("description", escape(str(camp.get("description", "")))),
             ("scenes", escape(", ".join(map(str, camp.get("scenes", []))))),
             ("use cases", escape(", ".join(_names(camp.get("workloads") or camp.get("cases"))))),
             ("positions", escape(", ".join(_names(camp.get("positions"))))),
             ("optimiser", escape(json.dumps(camp.get("optimizer"))) if camp.get("optimizer") else ""),
             ("runs per position", escape(str(camp.get("runs")))),
             ("duration", escape(f"{camp.get('duration_s')} s, warm-up {camp.get('warmup_s')} s")),
             ("files", '<a href="../manifest.json">manifest.json</a> · '
                       '<a href="../campaign.json">campaign.json</a>')]
    hist = [(i.get("started"), i.get("status"), i.get("seconds"), i.get("runs_executed"),
             i.get("runs_reused"), i.get("runs_failed"),
             escape((i.get("executor") or {}).get("executor", "")) if isinstance(i.get("executor"), dict) else "",
             f"<code>{escape(' '.join(map(str, i.get('command', []))))}</code>")
            for i in m.get("invocations", [])]
    out = ['<h2 id="campaign">The campaign and its manifest</h2>', _kv(facts),
           "<h3>Invocations</h3>",
           _table(["started", "status", "seconds", "executed", "reused", "failed", "executor", "command"],
                  hist, "invocations", raw_html=(6, 7)) if hist else "<p>No invocation recorded.</p>"]
    if camp:
        out.append("<details><summary>The campaign's parameters</summary><pre>"
                   + escape(json.dumps(camp, indent=1)) + "</pre></details>")
    return out


def _headline_section(c: StoredCampaign) -> list[str]:
    out = ['<h2 id="headline">The headline beside the paper</h2>',
           "<p>The largest gain (\"up to\") of each method's position over the positions it is "
           "compared with (its own 10 m offsets), by the median over runs, beside the numbers of the "
           "paper's Section 5.2 (its evaluation; README.md, section \"The reproduction\"). "
           "\"like for like\" compares only with positions that serve at least as many UEs.</p>"]
    if "headline" not in c.tables:
        rows = [(ref, wl, p.get("throughput_gain_pct"), p.get("delay_reduction_pct"))
                for ref, by in PAPER_BY_REFERENCE.items() for wl, p in by.items()]
        return out + ['<p class="warn">This campaign has no tables/headline.csv: the paper\'s numbers only.</p>',
                      _table(["reference", "use case", "paper: throughput gain (%)",
                              "paper: delay reduction (%)"], rows, "headline-paper")]
    header, rows = c.tables["headline"]
    col = {h: i for i, h in enumerate(header)}

    def get(row: list[str], name: str) -> str:
        return row[col[name]] if name in col else ""

    def pct(row: list[str], name: str) -> str:
        v = _number(get(row, name))
        return "" if v is None else f"{v:+.1f}" if "paper" not in name else f"{v:g}"

    shown = []
    for row in rows:
        ref = get(row, "reference")
        shown.append((get(row, "scene"), get(row, "workload"), get(row, "radio"), LABELS.get(ref, ref),
                      pct(row, "up_to_throughput_gain_pct"), get(row, "vs_position_throughput"),
                      pct(row, "up_to_throughput_gain_same_service_pct"), pct(row, "paper_throughput_gain_pct"),
                      pct(row, "up_to_delay_reduction_pct"), get(row, "vs_position_delay"),
                      pct(row, "up_to_delay_reduction_same_service_pct"), pct(row, "paper_delay_reduction_pct")))
    out.append(_table(["scene", "use case", "radio", "method", "throughput gain, up to (%)", "vs position",
                       "like for like (%)", "paper (%)", "delay reduction, up to (%)", "vs position",
                       "like for like (%)", "paper (%)"], shown, "headline"))
    out.append('<p class="muted">All columns: <a href="tables/headline.html">tables/headline</a>.</p>')
    return out


def _figure_case(stem: str, cases: Iterable[tuple[str, str, str]]) -> str:
    """The case a figure belongs to: the longest ``scene-workload`` its name starts with."""
    best = ""
    for scene, workload, _ in cases:
        prefix = f"{scene}-{workload}-"
        if stem.startswith(prefix) and len(prefix) > len(best):
            best = prefix
    return best[:-1] if best else "other"


#: The order of a case's figures: the paper's two first, then this project's.
FIGURE_KINDS = ("throughput-ccdf", "delay-cdf", "service", "per-ue", "load-sweep")


def _figure_rank(path: Path) -> tuple[int, str]:
    stem = path.name[:-len(".png")]
    kind = next((i for i, k in enumerate(FIGURE_KINDS) if stem.endswith(k) or f"-{k}-" in stem),
                len(FIGURE_KINDS))
    return kind, stem


def _figures_section(c: StoredCampaign) -> list[str]:
    out = ['<h2 id="figures">Figures</h2>']
    if not c.figures:
        return out + ["<p>No figures (the campaign's figures/ is empty or absent).</p>"]
    groups: dict[str, list[Path]] = {}
    for path in c.figures:
        groups.setdefault(_figure_case(path.name[:-len(".png")], c.cases), []).append(path)
    for group, paths in groups.items():
        out.append(f"<h3>{escape(group)}</h3><div class=\"grid\">")
        for p in sorted(paths, key=_figure_rank):
            stem = p.name[:-len(".png")]
            pdf = p.with_name(stem + ".pdf")
            link = (f' · <a href="{_href("..", "figures", pdf.name)}">PDF</a>' if pdf.is_file() else "")
            wide = " wide" if stem.endswith("-per-ue") else ""
            out.append(f'<figure class="fig{wide}"><a href="{_href("..", "figures", p.name)}">'
                       f'<img src="{_href("..", "figures", p.name)}" alt="{escape(stem)}"></a>'
                       f"<figcaption>{escape(stem)}{link}</figcaption></figure>")
        out.append("</div>")
    return out


def _tables_section(c: StoredCampaign) -> list[str]:
    out = ['<h2 id="tables">Tables</h2><ul>']
    for name, (header, rows) in c.tables.items():
        md = c.root / "tables" / f"{name}.md"
        extra = f' · <a href="{_href("..", "tables", md.name)}">Markdown</a>' if md.is_file() else ""
        out.append(f'<li><a href="{_href("tables", name + ".html")}">{escape(name)}</a> '
                   f"({len(rows)} rows, {len(header)} columns) · "
                   f'<a href="{_href("..", "tables", name + ".csv")}">CSV</a>{extra}</li>')
    out.append("</ul>")
    for name in INDEX_TABLES:
        if name in c.tables and name != "headline":
            header, rows = c.tables[name]
            out += [f"<h3>{escape(name)}</h3>", _table(header, rows, f"table-{name}")]
    return out


def _position_summary(c: StoredCampaign, keys: list[str]) -> tuple[dict[str, Any] | None, str]:
    """The first valid result at a position, and a one-line summary of its runs."""
    results = [c.runs[k].result for k in keys if c.runs[k].result is not None]
    if not results:
        return None, "no valid result"
    thr = statistics.median(r["aggregate"].get("throughput_mbps") or 0.0 for r in results)
    los = sum(1 for u in results[0]["ues"] if u.get("los"))
    return results[0], (f"{plural(len(results), 'run')}, median throughput {thr:.1f} Mbit/s, "
                        f"{los} of {len(results[0]['ues'])} UEs in line of sight")


def _positions_section(c: StoredCampaign, views: dict[tuple[tuple[str, str, str], str], str]) -> list[str]:
    out = ['<h2 id="positions">Top views per case and position</h2>',
           "<p>Buildings with their roof height, the UEs, the UAV, and each UE's link to it: "
           "solid where ns-3 found a line of sight, dashed where it did not (from the runs' results).</p>"]
    several = len({case[2] for case in c.cases}) > 1
    for case, positions in c.cases.items():
        out.append(f"<h3>{escape(_case_name(case, several))}</h3><div class=\"grid\">")
        for position, keys in positions.items():
            view = views.get((case, position))
            _, summary = _position_summary(c, keys)
            here = sorted(((lab["run"], k) for k in keys for lab in c.runs[k].labels
                           if (lab["scene"], lab["workload"], lab["radio"], lab["position"]) == (*case, position)),
                          key=lambda rk: (_number(rk[0]) or 0, rk[0]))
            runs = " ".join(f'<a href="{_href("runs", k + ".html")}">{escape(r)}</a>' for r, k in here)
            img = (f'<img src="{_href("positions", view)}" alt="top view, {escape(position)}">' if view
                   else "<p>(no scene)</p>")
            out.append(f'<figure id="{escape(slug(view or position))}">{img}<figcaption>'
                       f"<b>{escape(LABELS.get(position, position))}</b> ({escape(position)}): "
                       f"{escape(summary)}. Runs: {runs}</figcaption></figure>")
        out.append("</div>")
    return out


def _runs_section(c: StoredCampaign) -> list[str]:
    rows = []
    for run in c.runs.values():
        result = run.result or {}
        agg = result.get("aggregate", {})
        status = ("ok" if run.result is not None else "failed" if run.failure else
                  f"invalid: {run.problem}" if run.problem else "missing")
        uav = result.get("uav") or run.spec.get("uav") or []
        for lab in run.labels:
            rows.append((f'<a href="{_href("runs", run.key + ".html")}">{escape(run.key)}</a>',
                         lab["scene"], lab["workload"], lab["radio"], lab["position"], lab["run"],
                         escape(", ".join(f"{float(v):g}" for v in uav)),
                         agg.get("throughput_mbps"), agg.get("offered_mbps"), agg.get("mean_delay_ms"),
                         result.get("wall_seconds"), escape(status)))
    rows.sort(key=lambda r: tuple(str(v) for v in r[1:6]))
    return ['<h2 id="runs">Runs</h2>',
            f"<p>{len(c.runs)} stored runs; each links to its spec, its result and the command that "
            "re-runs it. A run that serves two labels (the same spec) is listed under each.</p>",
            _table(["key", "scene", "use case", "radio", "position", "run", "UAV (x, y, z) m",
                    "throughput (Mbit/s)", "offered (Mbit/s)", "mean delay (ms)", "wall time (s)", "status"],
                   rows, "runs", raw_html=(0, 6, 11))]


# -- pages ---------------------------------------------------------------------

def _run_page(c: StoredCampaign, run: Run, views: dict[tuple[tuple[str, str, str], str], str]) -> str:
    nav = [("../index.html", "report"), ("../index.html#runs", "all runs")]
    body = [f"<h1>Run {escape(run.key)}</h1>",
            "<p>Re-run this spec alone (from the clone's root):</p>",
            f'<pre id="command">{escape(rerun_command(c.root, run.key))}</pre>',
            "<h2>Labels</h2>",
            _table(["scene", "use case", "radio", "position", "run"],
                   [(l["scene"], l["workload"], l["radio"], l["position"], l["run"]) for l in run.labels],
                   "labels")]
    shown = []
    for lab in run.labels:
        view = views.get(((lab["scene"], lab["workload"], lab["radio"]), lab["position"]))
        if view and view not in shown:
            shown.append(view)
    if shown:
        body.append('<div class="grid">' + "".join(
            f'<figure><img src="{_href("..", "positions", v)}" alt="top view"></figure>' for v in shown)
            + "</div>")
    spec = run.spec
    scene = spec.get("scene") if isinstance(spec.get("scene"), dict) else {}
    body += ["<h2>Spec</h2>",
             _kv([(k, f"<code>{escape(json.dumps(v))}</code>") for k, v in spec.items() if k != "scene"]
                 + [("scene", escape(f"{scene.get('name')}: {len(scene.get('buildings', []))} buildings, "
                                     f"{len(scene.get('ues', []))} UEs"))]),
             f'<p><a href="{_href("..", "..", "specs", run.key + ".json")}">the spec file</a> '
             "(with the whole scene)</p>"]
    body.append("<h2>Result</h2>")
    if run.result is None:
        why = (run.problem or (run.failure or {}).get("message") or "no result stored")
        body.append(f'<p class="warn">{escape(str(why))}</p>')
        if run.failure:
            body.append("<pre>" + escape(str(run.failure.get("stderr", ""))[-4000:]) + "</pre>")
    else:
        r = run.result
        body.append(_kv([(k, escape(str(v))) for k, v in r["aggregate"].items()]))
        ue_fields = list(dict.fromkeys(f for u in r["ues"] for f in u))
        body += ["<h3>Per UE</h3>",
                 _table(ue_fields, [[json.dumps(u.get(f)) if isinstance(u.get(f), (list, dict, bool))
                                     else u.get(f) for f in ue_fields] for u in r["ues"]], "ues")]
        rest = {k: v for k, v in r.items() if k not in ("aggregate", "ues")}
        body += ["<h3>Everything else</h3>",
                 _kv([(k, f"<code>{escape(json.dumps(v))}</code>") for k, v in rest.items()]),
                 f'<p><a href="{_href("..", "..", "runs", run.key + ".json")}">the result file</a></p>']
    return _page(f"{c.name}: run {run.key}", body, nav)


def _table_page(c: StoredCampaign, name: str) -> str:
    header, rows = c.tables[name]
    body = [f"<h1>{escape(c.name)}: {escape(name)}</h1>",
            f'<p>{len(rows)} rows from <a href="{_href("..", "..", "tables", name + ".csv")}">'
            f"tables/{escape(name)}.csv</a>; click a header to sort.</p>", _table(header, rows, "table")]
    return _page(f"{c.name}: {name}", body, [("../index.html", "report"), ("../index.html#tables", "tables")])


def _code_commit(root: Path) -> str:
    """The commit of the code that writes the report, "+ changes" if tracked files
    outside the campaign differ from it."""
    from .runner import git_commit  # here: the runner imports this module

    git = git_commit(root)
    return f"{git['commit'] or 'unknown'}{' + changes' if git['dirty'] else ''}"


def _index(c: StoredCampaign, views: dict[tuple[tuple[str, str, str], str], str]) -> str:
    nav = [("#campaign", "campaign"), ("#headline", "headline"), ("#figures", "figures"),
           ("#tables", "tables"), ("#positions", "top views"), ("#runs", "runs")]
    made = _code_commit(c.root)
    body = [f"<h1>Campaign {escape(c.name)}</h1>",
            f'<p class="muted">Made by <code>./vtopa report {escape(shown_path(c.root))}</code> from the stored '
            f"specs, results, tables and figures, with the code of commit <code>{escape(made)}</code>; "
            "it reads nothing from a network.</p>",
            *_manifest_section(c), *_headline_section(c), *_figures_section(c), *_tables_section(c),
            *_positions_section(c, views), *_runs_section(c)]
    return _page(f"Campaign {c.name}", body, nav)


def _uavs_of(spec: dict, result: dict | None) -> list[dict] | None:
    """The UAVs (position, channel) of a multi-UAV run, from its result or its spec; None for one."""
    if result is not None and result.get("uavs"):
        return [{"position": u["position"], "channel": u.get("channel_number")} for u in result["uavs"]]
    if spec.get("uavs"):
        return [{"position": u["position"], "channel": u.get("channel")} for u in spec["uavs"]]
    return None


def _views(c: StoredCampaign) -> dict[tuple[tuple[str, str, str], str], tuple[str, str]]:
    """(case, position) -> (file name, SVG text) of its top view."""
    several = len({case[2] for case in c.cases}) > 1
    out = {}
    for case, positions in c.cases.items():
        for position, keys in positions.items():
            result, _ = _position_summary(c, keys)
            spec = c.runs[keys[0]].spec
            scene = spec.get("scene")
            if not isinstance(scene, dict):
                continue
            uavs = _uavs_of(spec, result)
            if result is not None:
                uav, ues = result["uav"], [{"id": u["id"], "position": u["position"], "los": u.get("los"),
                                            "uav": u.get("uav")} for u in result["ues"]]
            else:
                owner = {uid: k for k, u in enumerate(spec.get("uavs") or []) for uid in u.get("ues", [])}
                uav = spec["uav"] if "uav" in spec else spec["uavs"][0]["position"]
                ues = [{"id": u["id"], "position": u["position"], "los": None, "uav": owner.get(u["id"])}
                       for u in scene.get("ues", [])]
            title = f"{_case_name(case, several)}: {LABELS.get(position, position)}"
            out[(case, position)] = (_view_file(case, position), top_view_svg(scene, uav, ues, title, uavs))
    return out


def _write(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def write_report(out_dir: str | Path) -> Path:
    """Write ``<out_dir>/report/`` and return its index.html.

    The report is built in a temporary directory beside it and then put in
    place, so a failure halfway leaves the previous report as it was."""
    c = read_campaign(out_dir)
    root = Path(out_dir)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=".report-", dir=root))
    except OSError as exc:
        raise ReportError(f"{root}: cannot write the report ({exc.strerror or exc}); make the directory "
                          "writable or copy the campaign elsewhere") from exc
    try:
        os.chmod(tmp, 0o755 & ~current_umask())
        views = _views(c)
        for name, svg in views.values():
            _write(tmp / "positions" / name, svg)
        names = {k: v[0] for k, v in views.items()}
        _write(tmp / "index.html", _index(c, names))
        for name in c.tables:
            _write(tmp / "tables" / f"{name}.html", _table_page(c, name))
        for run in c.runs.values():
            _write(tmp / "runs" / f"{run.key}.html", _run_page(c, run, names))
        target = root / REPORT_DIR
        old = None
        if target.exists() or target.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=".report-old-", dir=root))
            os.replace(target, old / REPORT_DIR)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target / "index.html"


def after_campaign(out_dir: Path, outcome: Any, log: Callable[[str], None] = print) -> Path | None:
    """The report at the end of ``./vtopa run``: written unless the campaign was
    interrupted; any failure here is a warning, never a lost result (the runs,
    tables and manifest are already stored)."""
    if getattr(outcome, "interrupted", False):
        return None
    try:
        index = write_report(out_dir)
    except Exception as exc:  # noqa: BLE001 - the report must never fail a finished campaign
        log(f"warning: the HTML report was not written ({type(exc).__name__}: {exc}); "
            f"./vtopa report {out_dir} makes it again")
        return None
    log(f"report: {index}")
    return index



def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="./vtopa report",
        description="Write a campaign's static HTML report into DIR/report/ (open DIR/report/index.html "
                    "in a browser; it works offline, from the file system).")
    parser.add_argument("dir", metavar="DIR", help="the campaign's output directory (e.g. results/paper-porto)")
    args = parser.parse_args(argv)
    try:
        index = write_report(args.dir)
    except CampaignError as exc:
        print(f"vtopa report: {exc}", file=sys.stderr)
        return 2
    print(f"report: {index}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
