"""replay.html: self-contained, and it renders and animates in headless Debian chromium."""

from __future__ import annotations

import dataclasses
import io
import re
from pathlib import Path

import numpy as np
import pytest
from test_sim_simulate import CERTIFICATE, MISSION, reach_plan

from drake_codesign.errors import InputError
from drake_codesign.sim import simulate
from drake_codesign.viz.colors import region_colors
from drake_codesign.viz.overlay import Label, add_overlay, overlay_html
from drake_codesign.viz.replay import (
    build_replay,
    display_scale,
    drone_span,
    save_replay_html,
)

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update",
    "--disable-sync",
]  # fmt: skip


@pytest.fixture(scope="module")
def replay(tmp_path_factory) -> Path:
    flown = simulate(MISSION, reach_plan(), CERTIFICATE)
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    return save_replay_html(
        path, MISSION, reach_plan(), flown, delta_position=0.2, certificate_name="lqr-test"
    )


def test_replay_is_one_self_contained_file(replay):
    html = replay.read_text()
    assert len(html) > 1_000_000  # three.js and meshcat inlined
    assert not re.search(r"<script[^>]+src=[\"']https?:", html)
    assert not re.search(r"<link[^>]+href=[\"']https?:", html)
    assert [p.name for p in replay.parent.iterdir()] == ["replay.html"]  # no temp file left


def test_scene_has_unique_drone_paths_and_every_region():
    flown = simulate(MISSION, reach_plan(), CERTIFICATE, duration=1.0)
    meshcat = build_replay(MISSION, reach_plan(), flown, delta_position=0.2)
    for name in MISSION.drone_names:
        assert meshcat.HasPath(f"/drones/{name}/rotor1")
        assert meshcat.HasPath(f"/paths/{name}/planned") and meshcat.HasPath(f"/bounds/{name}")
    for region in MISSION.regions:
        assert meshcat.HasPath(f"/regions/{region}")


def test_uavs_are_drawn_at_a_scale_that_does_not_dwarf_the_regions():
    smallest = min(float(np.min(b.upper - b.lower)) for b in MISSION.regions.values())
    assert smallest == pytest.approx(0.5)  # the goal box
    scale = display_scale(MISSION.regions)
    assert scale < 1.0 and scale * drone_span() <= 0.8 * smallest + 1e-12
    big = {"room": dataclasses.replace(MISSION.regions["goal"], lower=np.zeros(3),
                                       upper=np.full(3, 50.0))}  # fmt: skip
    assert display_scale(big) == 1.0  # true size when it fits


def test_page_has_title_notes_and_a_label_per_region_and_uav(replay):
    html = replay.read_text()
    assert html.count('id="dc-title"') == 1
    assert f"{MISSION.name}: replay of the simulated flight" in html
    assert "certificate lqr-test" in html and "no wind" in html
    assert "UAVs drawn at" in html and "so that the regions stay visible" in html
    for name in (*MISSION.drone_names, *MISSION.regions):
        assert f">{name}</div>" in html
    assert html.index('id="dc-panel"') > html.index("main.min.js")  # after meshcat's bundle


def test_overlay_escapes_text_and_needs_a_body():
    overlay = overlay_html("<b>x</b>", ["a & b"], [("red", "u<1>")],
                           [Label("</script>", "red", point=(0.0, 0.0, 1.0))])  # fmt: skip
    assert "<b>x</b>" not in overlay and "&lt;b&gt;" in overlay and "a &amp; b" in overlay
    assert "&lt;/script&gt;" in overlay
    assert add_overlay("<html><body>x</body></html>", "<i>o</i>").endswith(
        "x<i>o</i></body></html>"
    )
    with pytest.raises(ValueError, match="no </body>"):
        add_overlay("<html>", "o")


def test_disabled_meshcat_is_a_clear_error(monkeypatch, tmp_path):
    flown = simulate(MISSION, reach_plan(), CERTIFICATE, duration=1.0)
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "none")
    with pytest.raises(InputError, match="DRAKE_ALLOW_NETWORK: Meshcat is disabled"):
        save_replay_html(tmp_path / "replay.html", MISSION, reach_plan(), flown)
    assert not (tmp_path / "replay.html").exists()


def test_region_colours_follow_roles():
    colors = region_colors(["goal", "unsafe", "zone1", "zone2", "Deliver", "obstacle_2"])
    assert colors["goal"] == colors["Deliver"] and colors["goal"][1] > 0.5
    assert colors["unsafe"] == colors["obstacle_2"] and colors["unsafe"][0] > 0.8
    assert colors["zone1"] != colors["zone2"]
    assert len({colors["goal"], colors["unsafe"], colors["zone1"]}) == 3


@pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian chromium at /usr/bin/chromium")
def test_replay_renders_and_animates_offline_in_chromium(replay):
    from PIL import Image
    from playwright.sync_api import sync_playwright

    errors, external = [], []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.on(
                "request",
                lambda request: (
                    None
                    if request.url.startswith(("file:", "data:", "blob:"))
                    else external.append(request.url)
                ),
            )
            page.goto(replay.as_uri())
            page.wait_for_function(
                "() => window.viewer && viewer.animator && viewer.animator.duration > 0",
                timeout=30_000,
            )
            webgl = page.evaluate(
                "() => { const gl = viewer.renderer.getContext();"
                " return gl instanceof WebGLRenderingContext"
                " || gl instanceof WebGL2RenderingContext; }"
            )
            title = page.inner_text("#dc-title")
            page.wait_for_timeout(300)  # the overlay places labels every animation frame
            placed = page.evaluate(
                "() => Array.from(document.querySelectorAll('.dc-label')).map(d => {"
                " const r = d.getBoundingClientRect();"
                " return [d.textContent, d.style.display, r.left, r.top]; })"
            )
            duration = page.evaluate("() => viewer.animator.duration")
            autoplayed = page.evaluate("() => viewer.animator.mixer.time")
            # The replay autoplays once; on a loaded machine it may have played to its end
            # (and paused) before this line, so rewind it and play it from the start.
            page.evaluate("() => { viewer.animator.reset(); viewer.animator.play(); }")
            start = page.evaluate("() => viewer.animator.mixer.time")
            page.wait_for_timeout(1500)
            later = page.evaluate("() => viewer.animator.mixer.time")
            screenshot = page.screenshot()
        finally:
            browser.close()
    assert errors == [] and external == []
    assert webgl
    assert title == f"{MISSION.name}: replay of the simulated flight"
    assert sorted(p[0] for p in placed) == sorted((*MISSION.drone_names, *MISSION.regions))
    for text, display, left, top in placed:  # every label shown inside the 800 x 600 view
        assert display == "block" and 0 <= left <= 800 and 0 <= top <= 600, (text, left, top)
    assert duration == pytest.approx(MISSION.horizon, abs=0.2)
    assert autoplayed > 0  # it plays on its own when opened
    assert later > start
    pixels = np.asarray(Image.open(io.BytesIO(screenshot)).convert("L"), dtype=float)
    assert pixels.std() > 5.0  # not a blank page
