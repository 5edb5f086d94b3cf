"""The review page's layout in headless Chromium at 1280x800 and 1920x1080, on a generated
scene (seed 7) with a three-UAV plan: every key element visible (the element under its centre
is itself), inside the viewport and its scroll containers, and not overlapping its neighbours;
confirm offered only for a valid plan; a planning indicator with the stage and the elapsed
time; the map fitted to the zone, zoom and pan, layer toggles, sector labels apart, tracks
visible over the footprints (checked on the screenshot's pixels); the dashboard labelled with
its proposal; the playback state as it is (paused at 4:00 is not done).

Screenshots go to the test's tmp dir, or to $CRF_REVIEW_SHOTS when it is set."""

from __future__ import annotations

import io
import os
import shutil
import threading
from pathlib import Path

import pytest

from crf_compiler.review.flight import FlightRunner
from crf_compiler.review.planner import Draft
from crf_compiler.review.server import create_app
from crf_compiler.review.state import ReviewSession
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from tests.review.test_browser import ARGS, CHROMIUM
from tests.review.test_server import TOKEN, ServerThread
from tests.support.review import PROGRAM, FakeVerification
from tests.support.runtime_plans import plan_of, track

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        not CHROMIUM.exists(), reason="needs /usr/bin/chromium (apt-get install -y chromium)"
    ),
]

VIEWPORTS = [(1280, 800), (1920, 1080)]
TRACK_RGB = (31, 111, 235)  # UAV1's colour on the page (#1f6feb)


def _lanes(cx, cy, r, spacing, x_off=0.0):
    """A lawnmower over the zone's bounding square, clipped to the circle."""
    pts, y, flip = [], cy - r + spacing / 2, False
    while y < cy + r:
        half = max(0.0, (r * r - (y - cy) ** 2)) ** 0.5 * 0.95
        a, b = (cx - half + x_off, y), (cx + half + x_off, y)
        pts += [b, a] if flip else [a, b]
        flip, y = not flip, y + spacing
    return pts


class GatedPlanner:
    """Three UAVs over the zone; "invalid" in the intent (and no feedback yet) gives an invalid
    plan with a located diagnostic. While `hold` is set, planning waits for `gate` (so the page
    is seen while it plans), reporting its stages as the pipeline planner does."""

    def __init__(self, scene):
        self.scene = scene
        self.hold = False
        self.gate = threading.Event()
        self.entered = threading.Event()

    def __call__(self, intent, marks, feedback, progress):
        progress("grounding", "the request")
        progress("planning", f"{'feedback 1 of 1' if feedback else 'the request'}, attempt 1")
        progress("verifying", "candidate 1")
        self.entered.set()
        if self.hold:
            assert self.gate.wait(60)
        z = self.scene.zone
        cx, cy, r = z.center[0], z.center[1], z.radius_m
        alt = 40 + 10 * len(feedback)
        plan = plan_of(
            track("UAV1", "inspector", (0, -25), alt, _lanes(cx, cy, r, 160), "scene"),
            track("UAV2", "searcher", (0, 0), alt + 10, _lanes(cx, cy, r, 160, 40), "infrared"),
            track("UAV3", "relay", (0, 25), 60, [(cx - 0.3 * r, cy + 0.3 * r)], hover_s=600),
            mission="layout-test",
        )
        verdict, diags = "valid", []
        if "invalid" in intent and not feedback:
            verdict = "invalid"
            diags = [
                {
                    "code": "CRF-E301",
                    "severity": "error",
                    "message": "UAV1 and UAV2 closer than the separation",
                    "span": {"file": "m.crf", "line": 9, "column": 3},
                    "counterexample": {
                        "t_s": 240.0,
                        "positions": {"UAV1": [cx, cy, 40.0]},
                        "value": 2.0,
                        "limit": 10.0,
                    },
                }
            ]
        return Draft(
            "ok" if verdict == "valid" else "invalid",
            f"map and search the zone at {alt} m with a relay",
            {"analyze": "three UAVs", "sequence": "map, search, relay"},
            PROGRAM.format(alt=alt),
            FakeVerification(verdict, plan, diags),
        )


def fake_simulate(plan, scene, kb, **_):
    """The plan flown exactly, a state every 2 s (what the runtime's trace carries)."""

    class Result:
        pass

    doc = plan.to_json()
    end = max(tr["waypoints"][-1]["t_s"] for tr in doc["uavs"].values())
    states, t = [], 0.0
    while t <= end + 1e-9:
        uavs = {}
        for uid, tr in doc["uavs"].items():
            wps = tr["waypoints"]
            w = next((w for w in wps if w["t_s"] >= t), wps[-1])
            uavs[uid] = {"p": w["p"], "sensor": w["sensor"], "mode": "mission"}
        states.append({"kind": "state", "t_s": round(t, 2), "uavs": uavs})
        t += 2.0
    res = Result()
    res.trace_events = states
    res.metrics = {
        "success": True,
        "survivors_total": 3,
        "search_coverage": 0.93,
        "mapping_coverage": 0.97,
        "violations": [],
        "mission_time_s": end,
        "replans": 0,
    }
    return res


# -- geometry checks, in the page -----------------------------------------------------------
RECTS_JS = """(sels) => sels.map((s) => {
  const e = document.querySelector(s);
  if (!e) return { sel: s, missing: true };
  e.scrollIntoView({ block: "nearest", inline: "nearest" });
  const r = e.getBoundingClientRect(), cs = getComputedStyle(e);
  const top = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
  let clippedBy = null;
  for (let a = e.parentElement; a && a !== document.body; a = a.parentElement) {
    const o = getComputedStyle(a);
    if (o.overflowX === "visible" && o.overflowY === "visible") continue;
    const q = a.getBoundingClientRect();
    if (r.left < q.left - 1 || r.top < q.top - 1 || r.right > q.right + 1 || r.bottom > q.bottom + 1) {
      clippedBy = a.id || a.tagName; break;
    }
  }
  return { sel: s, x: r.left, y: r.top, w: r.width, h: r.height, display: cs.display,
    visibility: cs.visibility, hit: !!top && (top === e || e.contains(top)), clippedBy,
    vw: innerWidth, vh: innerHeight };
})"""


def rects(page, sels):
    return {r["sel"]: r for r in page.evaluate(RECTS_JS, sels)}


def check_shown(page, sels, where):
    """Each element exists, is displayed, has a size, is the element under its centre (not
    covered), lies inside the viewport and is not clipped by a scrolling ancestor."""
    out = rects(page, sels)
    for s, r in out.items():
        assert not r.get("missing"), f"{where}: {s} is missing"
        assert r["display"] != "none" and r["visibility"] != "hidden", f"{where}: {s} hidden"
        assert r["w"] >= 4 and r["h"] >= 4, f"{where}: {s} has no size: {r}"
        assert r["x"] >= -0.5 and r["y"] >= -0.5, f"{where}: {s} starts outside: {r}"
        assert r["x"] + r["w"] <= r["vw"] + 0.5, f"{where}: {s} past the right edge: {r}"
        assert r["y"] + r["h"] <= r["vh"] + 0.5, f"{where}: {s} past the bottom: {r}"
        assert r["clippedBy"] is None, f"{where}: {s} clipped by {r['clippedBy']}: {r}"
        assert r["hit"], f"{where}: {s} is covered by another element: {r}"
    return out


def overlap(a, b) -> float:
    w = min(a["x"] + a["w"], b["x"] + b["w"]) - max(a["x"], b["x"])
    h = min(a["y"] + a["h"], b["y"] + b["h"]) - max(a["y"], b["y"])
    return max(0.0, w) * max(0.0, h)


def check_apart(page, sels, where):
    out = rects(page, sels)
    for i, a in enumerate(sels):
        for b in sels[i + 1 :]:
            assert overlap(out[a], out[b]) < 1.0, f"{where}: {a} overlaps {b}: {out[a]} {out[b]}"
    return out


def sector_labels(page):
    return page.evaluate(
        """() => [...document.querySelectorAll('#l-sector-labels .sector-label')]
          .filter((t) => t.getAttribute('visibility') !== 'hidden')
          .map((t) => { const r = t.getBoundingClientRect();
            return { text: t.textContent, x: r.left, y: r.top, w: r.width, h: r.height }; })"""
    )


def track_pixels(png: bytes, box) -> int:
    """Pixels of UAV1's track colour inside `box` (a client rect) of a screenshot."""
    from PIL import Image

    img = Image.open(io.BytesIO(png)).convert("RGB")
    crop = img.crop(
        (int(box["x"]), int(box["y"]), int(box["x"] + box["w"]), int(box["y"] + box["h"]))
    )
    raw, (r0, g0, b0), n = crop.tobytes(), TRACK_RGB, 0
    for i in range(0, len(raw), 3):
        if abs(raw[i] - r0) < 40 and abs(raw[i + 1] - g0) < 40 and abs(raw[i + 2] - b0) < 40:
            n += 1
    return n


def view_box(page):
    return [float(v) for v in page.get_attribute("#map", "viewBox").split()]


def text(page, sel):
    return page.inner_text(sel)


LAYOUT = ["header", "#site", "#dialogue", "#dashboard"]
MAP_PARTS = ["#marks-bar", "#layers", "#map-wrap", ".slider", "#legend"]


@pytest.mark.parametrize("size", VIEWPORTS, ids=lambda s: f"{s[0]}x{s[1]}")
def test_page_layout(tmp_path, size):
    sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright")
    pytest.importorskip("PIL", reason="needs pillow to read the screenshots")
    width, height = size
    scene, kb = generate_scene(7), load_kb()
    planner = GatedPlanner(scene)
    work = tmp_path / "work"
    work.mkdir()
    session = ReviewSession(
        scene,
        kb,
        work,
        planner,
        flight_factory=lambda s, p: FlightRunner(s, p, simulate=fake_simulate),
    )
    app = create_app(session, TOKEN)
    shots_dir = Path(os.environ.get("CRF_REVIEW_SHOTS") or tmp_path)
    shots_dir.mkdir(parents=True, exist_ok=True)
    tag = f"{width}x{height}"

    def shot(page, name):
        path = shots_dir / f"{tag}-{name}.png"
        data = page.screenshot(path=str(path))
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
        return data

    with ServerThread(app) as url, sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=ARGS, headless=True)
        page = browser.new_page(viewport={"width": width, "height": height})
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(f"{url}/#token={TOKEN}")
        page.wait_for_selector("#l-base .zone")

        # -- the empty page: regions apart, map fitted to the zone ---------------------------
        parts = LAYOUT + MAP_PARTS[:-1] + ["#intent", "#send", "#zoom-in", "#zoom-fit"]
        check_shown(page, parts, "start")  # the legend is empty until there is a plan
        check_apart(page, LAYOUT, "start")
        check_apart(page, MAP_PARTS, "start")
        r = rects(page, ["#map", "#l-base .zone"])
        m, z = r["#map"], r["#l-base .zone"]
        assert z["x"] >= m["x"] - 1 and z["x"] + z["w"] <= m["x"] + m["w"] + 1, (m, z)
        assert z["y"] >= m["y"] - 1 and z["y"] + z["h"] <= m["y"] + m["h"] + 1, (m, z)
        assert min(z["w"], z["h"]) >= 0.75 * min(m["w"], m["h"]), ("zone not fitted", m, z)
        labels = sector_labels(page)
        assert len(labels) >= 4, labels  # A (NE) ... D (SE), one label per sector region
        assert len({lab["text"] for lab in labels}) == len(labels), labels
        for i, a in enumerate(labels):
            assert a["x"] >= m["x"] and a["x"] + a["w"] <= m["x"] + m["w"], a
            for b in labels[i + 1 :]:
                assert overlap(a, b) < 1.0, f"sector labels overlap: {a} {b}"

        # -- planning: a clear indicator with the stage and the elapsed time -----------------
        planner.hold = True
        page.fill("#intent", "map the zone, search it, keep a relay link (invalid first)")
        page.click("#send")
        assert planner.entered.wait(20)
        page.wait_for_function(
            "document.getElementById('planning-stage').textContent.includes('verifying')"
        )
        page.wait_for_function(
            "document.getElementById('planning-elapsed').textContent >= '0:02'", timeout=10_000
        )
        shown = check_shown(
            page, ["#planning", "#planning-stage", "#planning-elapsed", "#intent"], "planning"
        )
        assert shown["#planning"]["h"] >= 60, shown["#planning"]  # not a word in the header
        check_apart(page, ["#messages", "#planning", "#intent-form"], "planning")
        assert page.is_disabled("#send")
        assert "candidate 1" in text(page, "#planning-stage")
        assert "planning" in text(page, "#status")
        shot(page, "1-planning")
        planner.gate.set()
        page.wait_for_selector("#msg-p1 .badge.invalid")
        assert page.is_hidden("#planning")

        # -- an invalid plan: no confirm button, the reason instead ---------------------------
        assert page.locator("#confirm-p1").count() == 0
        reason = text(page, "#noconfirm-p1")
        assert "CRF-E301" in reason and "valid" in reason, reason
        acts = ["#noconfirm-p1", "#feedback-p1", "#reject-p1"]
        check_shown(page, acts, "invalid")
        check_apart(page, acts, "invalid")
        assert page.locator("#l-viol .violation").count() == 1
        shot(page, "2-invalid")

        # -- reject with feedback: a valid plan, confirm offered ------------------------------
        planner.hold = False
        page.fill("#feedback-p1", "fly 10 m higher")
        page.click("#reject-p1")
        page.wait_for_selector("#msg-p2 .badge.valid")
        acts = ["#confirm-p2", "#feedback-p2", "#reject-p2"]
        check_shown(page, acts, "valid")
        check_apart(page, acts, "valid")
        assert page.locator("#noconfirm-p2").count() == 0
        assert page.locator("#l-plan .track").count() == 3
        assert "p2" in text(page, "#dash-owner")

        # sector labels sit above the tracks and footprints: each is what is under its centre
        covered = page.evaluate(
            """() => [...document.querySelectorAll('#l-sector-labels .sector-label')]
              .filter((t) => t.getAttribute('visibility') !== 'hidden')
              .filter((t) => { const r = t.getBoundingClientRect();
                return document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2) !== t; })
              .map((t) => t.textContent)"""
        )
        assert not covered, f"sector labels covered: {covered}"

        # tracks stay visible over the footprints (pixels of the screenshot)
        page.evaluate(
            "() => { const s = document.getElementById('time'); s.value = 0; "
            "s.dispatchEvent(new Event('input')); }"
        )
        map_box = rects(page, ["#map"])["#map"]
        with_fp = track_pixels(shot(page, "3-valid"), map_box)
        page.uncheck("[data-layer~=l-cover]")
        assert page.eval_on_selector("#l-cover", "g => getComputedStyle(g).display") == "none"
        without_fp = track_pixels(page.screenshot(), map_box)
        page.check("[data-layer~=l-cover]")
        assert without_fp > 300, without_fp
        assert with_fp >= 0.7 * without_fp, (with_fp, without_fp)
        for name in ("l-plan", "l-links", "l-sectors", "l-obst", "l-viol", "l-prev"):
            box = f"[data-layer~={name}]"
            page.uncheck(box)
            assert page.eval_on_selector(f"#{name}", "g => getComputedStyle(g).display") == "none"
            page.check(box)
            assert page.eval_on_selector(f"#{name}", "g => getComputedStyle(g).display") != "none"
        assert len(sector_labels(page)) >= 4  # the labels came back with their sectors

        # -- zoom (buttons, wheel) and pan (drag) ----------------------------------------------
        fitted = view_box(page)
        page.click("#zoom-in")
        zoomed = view_box(page)
        assert zoomed[2] < 0.8 * fitted[2], (fitted, zoomed)
        cx, cy = map_box["x"] + map_box["w"] / 2, map_box["y"] + map_box["h"] / 2
        page.mouse.move(cx, cy)
        page.mouse.wheel(0, 300)
        assert view_box(page)[2] > zoomed[2]
        before = view_box(page)
        page.mouse.down()
        page.mouse.move(cx + 120, cy + 60, steps=6)
        page.mouse.up()
        after = view_box(page)
        assert after[0] < before[0] - 10 and after[1] < before[1] - 5, (before, after)
        assert after[2] == pytest.approx(before[2])
        labels = sector_labels(page)
        for i, a in enumerate(labels):
            for b in labels[i + 1 :]:
                assert overlap(a, b) < 1.0, f"sector labels overlap after zoom: {a} {b}"
        shot(page, "4-zoomed")
        page.click("#zoom-fit")
        assert view_box(page) == pytest.approx(fitted, rel=1e-3)

        # -- confirm, playback: playing, paused at 4:00 (not done), done only at the end -----
        page.click("#confirm-p2")
        page.wait_for_function(
            "document.getElementById('flight').textContent.includes('playing at')",
            timeout=30_000,
        )
        page.evaluate(
            "() => { const s = document.getElementById('time'); s.value = 240; "
            "s.dispatchEvent(new Event('input')); }"
        )
        state = text(page, "#flight")
        assert "paused at 4:00" in state and "done" not in state, state
        check_shown(page, ["#dash-owner", "#flight", "#play", "#abort"], "paused")
        check_apart(page, LAYOUT, "paused")
        assert "flight of p2" in text(page, "#uavs-title")
        shot(page, "5-paused")
        page.evaluate(
            "() => { const s = document.getElementById('time'); s.value = s.max; "
            "s.dispatchEvent(new Event('input')); }"
        )
        assert "done" in text(page, "#flight")

        # -- a newer proposal: the dashboard says whose it is ----------------------------------
        page.fill("#intent", "search the zone again")
        page.click("#send")
        page.wait_for_selector("#msg-p3 .badge.valid")
        assert "p3" in text(page, "#dash-owner")
        owner = text(page, "#flight-owner")
        assert "flight of p2" in owner and "not of the proposal shown" in owner, owner
        assert page.is_hidden("#metrics") and page.is_hidden("#flight-controls")
        assert "plan p3" in text(page, "#uavs-title")
        assert page.locator("#confirm-p3").count() == 0
        assert "already confirmed" in text(page, "#noconfirm-p3")
        check_shown(page, ["#dash-owner", "#flight-owner", "#show-flight", "#reject-p3"], "newer")
        check_apart(page, LAYOUT, "newer")
        shot(page, "6-newer")
        page.click("#show-flight")
        assert "p2" in text(page, "#dash-owner") and "(the proposal shown)" in text(
            page, "#flight-owner"
        )
        browser.close()
    assert not errors, errors
    if os.environ.get("CRF_REVIEW_SHOTS"):
        shutil.copy(work / "audit.jsonl", shots_dir / f"{tag}-audit.jsonl")
