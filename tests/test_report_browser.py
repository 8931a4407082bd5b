"""The campaign report in a real headless browser (Debian's chromium through
chromium-driver and Selenium): the committed campaign's report, made afresh
in a copy, is opened from the file system; every image loads, every local
link resolves, no request leaves the file system, the tables and figures are
there, a header click sorts, and a screenshot is kept as an artefact."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from urllib.parse import unquote, urldefrag, urlparse

import pytest

from simkit import REPO

CHROMIUM = shutil.which("chromium")
DRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or DRIVER is None,
    reason="Debian's chromium and chromium-driver are not installed (./setup.sh installs them: "
           "apt-get install chromium chromium-driver)")
webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed in .venv "
                                "(./setup.sh installs requirements.txt)")

PORTO = REPO / "results" / "paper-porto"
ARTIFACTS = Path(os.environ.get("VTOPA_ARTIFACTS") or REPO / "build" / "artifacts")


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """results/paper-porto copied (without its report) and reported on by the CLI."""
    out = tmp_path_factory.mktemp("porto") / "paper-porto"
    shutil.copytree(PORTO, out, ignore=shutil.ignore_patterns("report", "*.pdf"))
    proc = subprocess.run([sys.executable, "-m", "harness.report", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / "report"


@pytest.fixture(scope="module")
def browser():
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=1280,1600", "--allow-file-access-from-files"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"performance": "ALL", "browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def network_events(driver) -> list[dict]:
    """The CDP Network events since the last call (Chrome's performance log)."""
    events = []
    for entry in driver.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        if message.get("method", "").startswith("Network."):
            events.append(message)
    return events


def page_problems(driver, url: str, requests: list[str] | None = None) -> list[str]:
    """Load ``url`` and list what is wrong: a broken image, a local link to
    nothing, a link or request that leaves the file system, a failed load,
    a JavaScript error.  requests: if given, receives every requested URL."""
    network_events(driver)  # drop what came before
    driver.get(url)
    problems = []
    images = driver.execute_script(
        "return Array.from(document.images).map(i => [i.currentSrc || i.src, i.complete, i.naturalWidth]);")
    problems += [f"image not loaded: {src}" for src, complete, width in images if not (complete and width > 0)]
    ids = set(driver.execute_script("return Array.from(document.querySelectorAll('[id]')).map(e => e.id);"))
    here = urldefrag(driver.current_url).url
    for href in driver.execute_script("return Array.from(document.links).map(a => a.href);"):
        target, fragment = urldefrag(href)
        scheme = urlparse(target).scheme
        if scheme != "file":
            problems.append(f"link that leaves the file system: {href}")
            continue
        path = Path(unquote(urlparse(target).path))
        if not path.exists():
            problems.append(f"link to a missing file: {href}")
        elif fragment and target == here and fragment not in ids:
            problems.append(f"link to a missing anchor: {href}")
    for event in network_events(driver):
        params = event.get("params", {})
        if event["method"] == "Network.requestWillBeSent":
            req = params["request"]["url"]
            if requests is not None:
                requests.append(req)
            if not req.startswith(("file://", "data:")):
                problems.append(f"request that leaves the file system: {req}")
        elif event["method"] == "Network.loadingFailed":
            problems.append(f"failed load: {params.get('errorText')}")
    problems += [f"console: {e['message']}" for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    return problems


def test_index_loads_offline_with_every_image_and_link(report, browser):
    seen: list[str] = []
    assert page_problems(browser, report.joinpath("index.html").as_uri(), seen) == []
    # The log saw the page's own requests (so an empty log cannot pass for a clean one).
    assert report.joinpath("index.html").as_uri() in seen
    assert any(u.endswith(".svg") for u in seen) and any(u.endswith(".png") for u in seen)
    figures = browser.find_elements("css selector", "figure.fig img")
    assert len(figures) == len(list((PORTO / "figures").glob("*.png"))) > 0
    views = browser.find_elements("css selector", "#positions ~ div.grid img")
    runs = json.loads((PORTO / "manifest.json").read_text())["runs_total"]
    assert len(views) == len(list(report.joinpath("positions").glob("*.svg"))) > 0
    for table in ("invocations", "headline", "table-summary", "runs"):
        rows = browser.find_elements("css selector", f"table#{table} tbody tr")
        assert rows, table
    assert len(list(report.joinpath("runs").glob("*.html"))) == runs
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    browser.set_window_size(1280, 1600)
    assert browser.save_screenshot(str(ARTIFACTS / "report.png"))
    assert (ARTIFACTS / "report.png").stat().st_size > 10_000


def test_clicking_a_header_sorts_the_runs_table(report, browser):
    browser.get(report.joinpath("index.html").as_uri())
    headers = browser.find_elements("css selector", "table#runs thead th")
    col = [h.text for h in headers].index("throughput (Mbit/s)")

    def column() -> list[float]:
        cells = browser.execute_script(
            "return Array.from(document.querySelectorAll('table#runs tbody tr'))"
            ".map(r => r.cells[arguments[0]].getAttribute('data-v') ?? r.cells[arguments[0]].textContent);", col)
        return [float(c) for c in cells if c not in ("", "-")]

    before = column()
    assert before != sorted(before)  # the table starts in campaign order, not by throughput
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'})", headers[col])
    headers[col].click()
    assert column() == sorted(before)
    assert headers[col].get_attribute("aria-sort") == "ascending"
    headers[col].click()
    assert column() == sorted(before, reverse=True)


def test_drill_down_pages_resolve_and_name_their_command(report, browser):
    index = report.joinpath("index.html").as_uri()
    browser.get(index)
    links = browser.execute_script(
        "return Array.from(document.querySelectorAll('table#runs a')).map(a => a.href);")
    assert len(links) > 3
    for url in links[:2] + links[-1:]:
        assert page_problems(browser, url) == [], url
        key = Path(urlparse(url).path).stem
        command = browser.find_element("id", "command").text
        assert command.startswith("./vtopa simulate ") and command.endswith(" -o result.json")
        spec = command.split()[2]
        assert (REPO / spec if not spec.startswith("/") else Path(spec)).is_file(), command
        assert Path(spec).name == f"{key}.json"
        assert browser.find_elements("css selector", "table#ues tbody tr")
    table_page = report.joinpath("tables", "summary.html").as_uri()
    assert page_problems(browser, table_page) == []
    assert browser.find_elements("css selector", "table#table tbody tr")


def test_the_checks_catch_a_broken_image_and_an_outside_request(tmp_path, browser):
    """The checks themselves: a page with a missing image, a dead link and a
    request to a local port (nothing leaves the machine) must fail them."""
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><body><img src="missing.png">'
                    '<img src="http://127.0.0.1:9/x.png"><a href="nowhere.html">x</a></body></html>')
    problems = page_problems(browser, page.as_uri())
    assert any(p.startswith("image not loaded") and "missing.png" in p for p in problems), problems
    assert any(p.startswith("request that leaves") and "127.0.0.1" in p for p in problems), problems
    assert any(p.startswith("link to a missing file") for p in problems), problems
