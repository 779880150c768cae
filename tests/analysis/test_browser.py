"""Every kind of HTML report fistool writes, rendered in a real headless Chromium: no console
errors, every image loaded, every link to a file that exists.

Chromium comes from Debian (``.ci/run`` installs it when absent), driven by Playwright's Python
package with that executable (Playwright downloads nothing here). Without either, the test
skips on a developer's machine and fails in CI (``CI`` set), so it cannot pass unseen.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from fistool.analysis.compare import compare_logs
from fistool.analysis.report import analyze_log
from fistool.analysis.suite import run_suite
from fistool.log.record import run_and_log

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Chromium's own background connections are refused on a closed network: switched off.
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if CHROMIUM is None or sync_playwright is None:
        missing = "chromium" if CHROMIUM is None else "playwright"
        if os.environ.get("CI"):
            pytest.fail(f"{missing} is missing: .ci/run installs it; the report test must run")
        pytest.skip(f"{missing} is not installed (Debian's chromium; pip install playwright)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> dict[str, Path]:
    """One of each: a run's report, a comparison of two runs, a suite with a grid."""
    tmp = tmp_path_factory.mktemp("html")
    logs = []
    for controller in ("utility", "baseline-trot"):
        log = tmp / f"{controller}.mcap"
        run_and_log("push-forward", ["duration_s=3"], controller=controller, out=log)
        logs.append(log)
    analyze_log(logs[0], tmp / "run")
    compare_logs([str(p) for p in logs], tmp / "compare")
    suite = tmp / "suite.toml"
    suite.write_text(  # a push grid: the suite report draws its push map
        'suite = "html"\ndescription = "two pushes on a standing robot"\n[[grids]]\n'
        'name = "stand-{direction_deg}"\nscenario = "stand"\n'
        "axes = { direction_deg = [0, 90], impulse_Ns_per_kg = [0.5] }\n"
        'set = ["duration_s=2", "pushes=[{t_s=0.5, direction_deg={direction_deg}, '
        'impulse_Ns_per_kg={impulse_Ns_per_kg}, duration_s=0.1}]"]\n'
        'expect = ["fell = false"]\n'
    )
    run_suite(str(suite), tmp / "suite", jobs=1)
    return {
        "run": tmp / "run" / "index.html",
        "comparison": tmp / "compare" / "index.html",
        "suite": tmp / "suite" / "index.html",
        "suite run": tmp / "suite" / "runs" / "stand-0" / "index.html",
    }


@pytest.mark.parametrize("kind", ["run", "comparison", "suite", "suite run"])
def test_a_report_renders_with_no_error_every_image_and_link_whole(browser, reports, kind):
    page_path = reports[kind]
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    failed: list[str] = []
    page.on("requestfailed", lambda r: failed.append(r.url))
    page.goto(page_path.as_uri())
    page.wait_for_load_state("load")
    assert errors == [] and failed == []
    images = page.eval_on_selector_all(
        "img", "els => els.map(e => [e.alt || e.src.slice(0, 40), e.complete, e.naturalWidth])"
    )
    assert images, f"the {kind} report shows no figure"
    assert [alt for alt, complete, width in images if not complete or width == 0] == []
    hrefs = page.eval_on_selector_all("a", "els => els.map(e => e.href)")
    for href in hrefs:
        url = urlparse(href)
        assert url.scheme == "file", f"{href}: a report links only to its own files"
        assert Path(unquote(url.path)).is_file(), f"{kind}: broken link {href}"
    if kind == "suite":
        assert len(hrefs) == 2  # each run's report
    assert page.title()
    # Nothing runs off the page sideways (a long note once did) at a laptop's width.
    width = page.evaluate("[document.documentElement.scrollWidth, window.innerWidth]")
    assert width[0] <= width[1], f"{kind}: {width[0]} px wide in a {width[1]} px window"
    page.close()
