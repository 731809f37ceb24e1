"""The HTML report in a real browser: headless Chromium driven by Selenium.

Sorting by a header, an event row or a failing criterion opening its zoom, the
segment table's filter and pages, no script errors, no wrapped cells at 1400 px.
Skipped where /usr/bin/chromium (Debian's ``chromium`` and ``chromium-driver``) is
absent; ``.ci/run`` installs them.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from yawq.outputs.html import PAGE_ROWS, html_report

CHROMIUM = Path("/usr/bin/chromium")
DRIVER = Path("/usr/bin/chromedriver")
if not (CHROMIUM.exists() and DRIVER.exists()):
    pytest.skip(
        "headless Chromium absent: /usr/bin/chromium and /usr/bin/chromedriver "
        "(apt-get install chromium chromium-driver)",
        allow_module_level=True,
    )
webdriver = pytest.importorskip(
    "selenium.webdriver", reason="selenium absent: pip install '.[test]'"
)
from selenium.webdriver.common.by import By  # noqa: E402

#: the flags that work in a container as root, with nothing fetched from the network
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")  # fmt: skip
WIDTH = 1400


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """One headless Chromium for the module, 1400 px wide, its console log kept."""
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    with tempfile.TemporaryDirectory() as profile:
        for flag in (*FLAGS, f"--user-data-dir={profile}", f"--window-size={WIDTH},1000"):
            opts.add_argument(flag)
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
        driver = webdriver.Chrome(service=Service(str(DRIVER)), options=opts)
        driver.set_page_load_timeout(60)
        try:
            yield driver
        finally:
            driver.quit()


def _open(driver: Any, page: Path) -> None:
    driver.get(page.as_uri())
    driver.get_log("browser")  # start each test with an empty console


def _console_errors(driver: Any) -> list[str]:
    return [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _column(driver: Any, table: str, i: int) -> list[float]:
    """The sort values (data-v) of column ``i`` of the visible rows, in page order."""
    return driver.execute_script(  # type: ignore[no-any-return]
        "return Array.from(document.querySelectorAll(arguments[0] + ' tbody tr'))"
        ".filter(r => !r.hidden).map(r => parseFloat(r.cells[arguments[1]].dataset.v));",
        f"#{table}",
        i,
    )


def _header(driver: Any, table: str, name: str) -> tuple[Any, int]:
    heads = driver.find_elements(By.CSS_SELECTOR, f"#{table} thead th")
    i = [h.text.replace("\n", " ").rstrip(" ▲▼") for h in heads].index(name)
    return heads[i], i


def _in_view(driver: Any, element: Any) -> bool:
    return driver.execute_script(  # type: ignore[no-any-return]
        "const r = arguments[0].getBoundingClientRect();"
        "return r.top >= -1 && r.top < window.innerHeight;",
        element,
    )


@pytest.fixture(scope="module")
def page(real_report: tuple[str, Path]) -> tuple[Path, dict[str, Any]]:
    """The report of the real track excerpt (criteria failing) and its summary."""
    _, out = real_report
    summ = json.loads((out / "stanford_corners.summary.json").read_text())
    return out / "stanford_corners.report.html", summ


def test_a_header_click_sorts_by_the_number(browser: Any, page: tuple[Path, dict]) -> None:
    path, summ = page
    _open(browser, path)
    th, i = _header(browser, "events", "peak a_y")
    th.click()
    got = _column(browser, "events", i)
    assert got == sorted(e["peak_ay"] for e in summ["events"])  # ascending, by number
    assert th.get_attribute("aria-sort") == "ascending"
    th.click()
    assert _column(browser, "events", i) == got[::-1]
    # start times as numbers, not text ("13.13 s" after "8.32 s")
    th, i = _header(browser, "events", "start")
    th.click()
    starts = _column(browser, "events", i)
    assert starts == sorted(starts) and len(starts) == len(summ["events"])
    th, i = _header(browser, "segments", "duration")
    th.click()
    th.click()  # descending
    durations = _column(browser, "segments", i)
    assert durations == sorted((s["duration_s"] for s in summ["segments"]), reverse=True)
    assert _console_errors(browser) == []


def test_an_event_row_opens_its_zoom(browser: Any, page: tuple[Path, dict]) -> None:
    path, summ = page
    _open(browser, path)
    n = len(summ["events"]) - 1
    zoom = browser.find_element(By.ID, f"event-{n}")
    assert zoom.get_attribute("open") is None  # folded until asked for
    row = browser.find_elements(By.CSS_SELECTOR, "#events tbody tr")[n]
    row.find_elements(By.TAG_NAME, "td")[1].click()  # the kind: not the link
    assert browser.execute_script("return location.hash") == f"#event-{n}"
    assert zoom.get_attribute("open") is not None
    assert _in_view(browser, zoom)
    img = zoom.find_element(By.TAG_NAME, "img")
    assert browser.execute_script("return arguments[0].naturalWidth", img) == 1100  # drawn
    assert _console_errors(browser) == []


def test_a_failing_criterion_opens_its_zoom(browser: Any, page: tuple[Path, dict]) -> None:
    path, summ = page
    _open(browser, path)
    links = browser.find_elements(By.CSS_SELECTOR, "#criteria a.zoom-link")
    assert len(links) == sum(not c["passed"] for c in summ["checks"]) == 2
    target = links[1].get_attribute("href").split("#")[1]
    browser.execute_script("arguments[0].scrollIntoView()", links[1])
    links[1].click()
    zoom = browser.find_element(By.ID, target)
    assert zoom.get_attribute("open") is not None and _in_view(browser, zoom)
    # the same link again, after the zoom was folded: it opens again
    browser.execute_script("arguments[0].open = false; window.scrollTo(0, 0)", zoom)
    browser.execute_script("arguments[0].scrollIntoView()", links[1])
    links[1].click()
    assert zoom.get_attribute("open") is not None and _in_view(browser, zoom)
    assert _console_errors(browser) == []


def test_the_segment_filter_and_pages(
    browser: Any, page: tuple[Path, dict], tmp_path: Path
) -> None:
    _, summ = page
    many = [dict(s, index=i) for i, s in enumerate(summ["segments"] * 12)]  # > 4 pages
    path = tmp_path / "many.report.html"
    path.write_text(html_report(dict(summ, segments=many)), "utf-8")
    _open(browser, path)

    def visible() -> list[list[str]]:
        return browser.execute_script(  # type: ignore[no-any-return]
            "return Array.from(document.querySelectorAll('#segments tbody tr'))"
            ".filter(r => !r.hidden && r.offsetHeight > 0)"
            ".map(r => [r.dataset.state, r.cells[0].dataset.v, r.cells[4].dataset.v]);"
        )

    info = browser.find_element(By.ID, "seg-info")
    rows = visible()
    assert [int(r[1]) for r in rows] == list(range(PAGE_ROWS))
    assert (
        info.text == f"{len(many)} of {len(many)} segments, page 1 of {-(-len(many) // PAGE_ROWS)}"
    )
    browser.find_element(By.ID, "seg-next").click()
    assert [int(r[1]) for r in visible()] == list(range(PAGE_ROWS, 2 * PAGE_ROWS))
    from selenium.webdriver.support.ui import Select

    Select(browser.find_element(By.ID, "seg-state")).select_by_value("under")
    rows = visible()
    under = [s for s in many if s["state"] == "under"]
    assert {r[0] for r in rows} == {"under"} and len(rows) == min(len(under), PAGE_ROWS)
    minimum = browser.find_element(By.ID, "seg-min")
    minimum.clear()
    minimum.send_keys("1.5")
    rows = visible()
    want = [s["index"] for s in under if s["duration_s"] >= 1.5]
    assert 0 < len(want) <= PAGE_ROWS and [int(r[1]) for r in rows] == want
    assert info.text.startswith(f"{len(want)} of {len(many)} segments")
    Select(browser.find_element(By.ID, "seg-state")).select_by_value("")
    Select(browser.find_element(By.ID, "seg-size")).select_by_value("all")
    minimum.clear()
    minimum.send_keys("0")
    assert len(visible()) == len(many)
    assert _console_errors(browser) == []


def test_no_cell_wraps_at_1400_px(browser: Any, page: tuple[Path, dict], tmp_path: Path) -> None:
    """Every cell's text is one line box, every row of a table the same height; the
    wide events table scrolls in its own box, not the page."""
    path, _ = page
    _open(browser, path)
    assert browser.execute_script("return window.innerWidth") == WIDTH
    found = browser.execute_script(
        """
        const out = {};
        for (const id of ['criteria', 'states', 'events', 'segments']) {
          const rows = Array.from(document.querySelectorAll('#' + id + ' tbody tr'));
          const heights = rows.map(r => r.getBoundingClientRect().height);
          let tallest = 0;  // the text of a cell, top of its first line to foot of its last
          for (const td of document.querySelectorAll('#' + id + ' tbody td')) {
            const walk = document.createTreeWalker(td, NodeFilter.SHOW_TEXT);
            let top = Infinity, foot = -Infinity;
            for (let t = walk.nextNode(); t; t = walk.nextNode()) {
              if (!t.textContent.trim()) continue;
              const range = document.createRange();
              range.selectNodeContents(t);
              for (const r of range.getClientRects()) {
                top = Math.min(top, r.top);
                foot = Math.max(foot, r.bottom);
              }
            }
            if (foot > top) {
              const em = parseFloat(getComputedStyle(td).fontSize);
              tallest = Math.max(tallest, (foot - top) / em);
            }
          }
          out[id] = [rows.length, Math.min(...heights), Math.max(...heights), tallest];
        }
        out.page = [document.documentElement.scrollWidth, window.innerWidth];
        return out;
        """
    )
    for table in ("criteria", "states", "events", "segments"):
        n, lo, hi, tallest = found[table]
        assert n > 0, table
        assert 0.8 < tallest < 1.8, (table, tallest)  # one line of text (two would be > 2.3 em)
        assert hi - lo <= 1.0, (table, lo, hi)
    width, inner = found.pop("page")
    assert width <= inner  # no sideways scroll of the page itself
    shot = tmp_path / "report-1400.png"
    assert browser.save_screenshot(str(shot))
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _console_errors(browser) == []
