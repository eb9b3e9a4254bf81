"""The reports in a real browser (issue 6): Debian's chromium and chromedriver through selenium load each
report from a file:// path with the network switched off; every image has loaded, the console is
clean and no request leaves the machine. A full-page screenshot is saved (COW_SCREENSHOT_DIR, default
the test's temporary folder) to be looked at.

Skipped, with the reason, only where chromium/chromedriver are not installed (`make test` installs them
with apt-get when it runs as root)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from cow_pipeline.cli import main

from .conftest import PATIENT

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install -e '.[test]')")
if not (Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()):
    pytest.skip("Debian's chromium and chromium-driver are not installed (apt-get install chromium chromium-driver; "
                "`make test` does this when run as root)", allow_module_level=True)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--disable-quic",
                "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-extensions", "--window-size=1280,1000",
                f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    drv = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    drv.execute_cdp_cmd("Network.enable", {})
    drv.execute_cdp_cmd("Network.emulateNetworkConditions", {"offline": True, "latency": 0, "downloadThroughput": 0,
                                                             "uploadThroughput": 0})
    # a new Chromium opens its own new-tab page (chrome://new-tab-page/..., loaded from the browser itself);
    # leave it for a blank page before any report, so that its requests are not counted as the report's
    drv.get("about:blank")
    yield drv
    drv.quit()


def load_and_check(drv, page: Path, shot: Path) -> dict:
    drv.get_log("performance")  # drop what came before
    drv.get_log("browser")
    drv.get(page.resolve().as_uri())
    drv.execute_script("return document.readyState")
    images = drv.execute_script(
        "return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth, i.naturalHeight]);")
    console = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
    requests = []
    for entry in drv.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        if msg["method"] == "Network.requestWillBeSent":
            requests.append(msg["params"]["request"]["url"])
    height = drv.execute_script("return document.documentElement.scrollHeight")
    drv.set_window_size(1280, min(int(height) + 100, 16000))
    drv.save_screenshot(str(shot))
    drv.set_window_size(1280, 1000)
    return {"images": images, "console": console, "requests": requests,
            "title": drv.title, "text": drv.find_element("tag name", "body").text}


def screenshot_dir(tmp_path) -> Path:
    d = Path(os.environ.get("COW_SCREENSHOT_DIR") or tmp_path)
    d.mkdir(parents=True, exist_ok=True)
    return d


def assert_offline_page(res):
    assert res["images"], "the page shows no image"
    for alt, complete, w, h in res["images"]:
        assert complete and w > 0 and h > 0, f"image '{alt}' did not load"
    assert res["console"] == [], res["console"]
    # chrome:// pages are the browser's own (served from its binary, never the network)
    outside = [u for u in res["requests"] if not u.startswith(("file://", "data:", "chrome://"))]
    assert outside == [], outside


def test_patient_report_in_chromium(browser, results_root, tmp_path):
    page = results_root / PATIENT.name / "report.html"
    shot = screenshot_dir(tmp_path) / "patient_report.png"
    res = load_and_check(browser, page, shot)
    print(f"screenshot: {shot}")
    assert_offline_page(res)
    assert len(res["images"]) >= 5
    assert PATIENT.name in res["title"]
    for heading in ("At a glance", "Figures", "Metrics per scenario and vessel", "Wave intensity", "Solver",
                    "Inputs and provenance"):
        assert heading in res["text"]


def test_cohort_report_in_chromium(browser, results_root, tmp_path):
    results = tmp_path / "results"
    shutil.copytree(results_root / PATIENT.name, results / "patient_a")
    shutil.copytree(results_root / PATIENT.name, results / "patient_b")
    assert main(["cohort", str(results), "--out", str(results / "cohort")]) == 0
    shot = screenshot_dir(tmp_path) / "cohort_report.png"
    res = load_and_check(browser, results / "cohort" / "report.html", shot)
    print(f"screenshot: {shot}")
    assert_offline_page(res)
    assert "patient_a" in res["text"] and "patient_b" in res["text"]
    # the link to a patient's report resolves to the file beside it
    href = browser.find_element("link text", "../patient_a/report.html").get_attribute("href")
    assert href == (results / "patient_a" / "report.html").resolve().as_uri()


def test_the_checks_catch_a_page_that_calls_out(browser, tmp_path):
    """Negative control: a page with an image from a server and a script error fails every check."""
    page = tmp_path / "bad.html"
    page.write_text('<html><body><img alt="remote" src="http://127.0.0.1:9/x.png">'
                    '<script>undefined_function()</script></body></html>')
    res = load_and_check(browser, page, tmp_path / "bad.png")
    assert [u for u in res["requests"] if u.startswith("http://127.0.0.1:9/")]
    assert res["images"][0][2] == 0
    assert res["console"]
