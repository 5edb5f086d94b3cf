"""The review page in Debian's chromium, headless: intent, plan on the map, reject, confirm,
playback; a screenshot of the map."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.review.test_server import TOKEN, ServerThread, make_app

CHROMIUM = Path("/usr/bin/chromium")
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not CHROMIUM.exists(), reason="needs /usr/bin/chromium (apt-get install -y chromium)"
    ),
]


def test_operator_flow_in_the_browser(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright")
    app, session = make_app(tmp_path / "work")
    (tmp_path / "work").mkdir(exist_ok=True)
    with ServerThread(app) as url, sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": 1400, "height": 850})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{url}/#token={TOKEN}")
        page.wait_for_selector("#l-base .zone")
        page.fill("#intent", "look east of the base")
        page.click("#send")
        page.wait_for_selector("#msg-p1 .badge.valid")
        assert page.locator("#l-plan .track").count() == 1
        assert page.locator("#l-uavs .uav-marker").count() >= 1
        page.fill("#feedback-p1", "fly 10 m higher")
        page.click("#reject-p1")
        page.wait_for_selector("#msg-p2 .badge.valid")
        assert page.locator("#l-prev .prev-track").count() == 1  # the old plan, for comparison
        assert "40 m" in page.inner_text("#msg-p2 .diff")
        page.click("#confirm-p2")
        page.wait_for_function(
            "document.getElementById('flight').textContent.includes('done')"
            " || document.getElementById('flight').textContent.includes("
            "'playback')",
            timeout=60_000,
        )
        page.wait_for_function("+document.getElementById('time').value > 0", timeout=20_000)
        shot = tmp_path / "review.png"
        page.screenshot(path=str(shot))
        browser.close()
    assert not errors, errors
    assert shot.stat().st_size > 20_000
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    kinds = [e["kind"] for e in session.audit.entries()]
    assert kinds[:5] == ["proposal", "rejection", "proposal", "confirmation", "flight_start"]
