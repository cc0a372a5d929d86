"""The report in a real browser (headless Chromium driven by Playwright): the default ``debug=tiny`` run's
``report.html`` renders its 3D canvas and plots from disk with no network, logs no console error, and
its buttons and slider change the picture. ``make test-browser`` installs Chromium and runs it."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="no Chromium (make test-browser installs Debian's)"),
]
playwright = pytest.importorskip("playwright.sync_api", reason="playwright not installed (make test-browser)")
ARGS = ["--no-sandbox", "--disable-gpu", "--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-quic"]


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), np.int16)


def _drawn(img: np.ndarray) -> float:
    """Fraction of pixels that are neither the page's white nor plotly's pale plot background: what the
    figure drew (a line plot draws a few per cent; a blank or failed one none)."""
    return float((np.abs(img - 255).sum(-1) > 60).mean())


def _colours(img: np.ndarray) -> int:
    return len(np.unique(img.reshape(-1, 3), axis=0))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from inrjax.app import config as config_lib
    from inrjax.app.run import run

    out = tmp_path_factory.mktemp("tiny")
    run(config_lib.compose_typed(["debug=tiny", "progress=false", "mesh=cubes"]), out)
    return out / "report.html"


def test_report_renders_offline_without_errors_and_reacts(report):
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 1000})
        errors, requests = [], []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(report.as_uri())
        page.wait_for_selector("#meshes canvas", timeout=30_000)
        page.wait_for_timeout(1500)
        assert not errors, errors
        assert all(u.startswith(("file:", "data:", "blob:")) for u in requests), requests
        shots = {}
        for div in ("trajectory", "meshes", "slices", "loss"):
            shots[div] = _pixels(page.locator(f"#{div}").screenshot())
            assert _drawn(shots[div]) > 0.01 and _colours(shots[div]) > 30, div
        # the WebGL canvas itself holds a picture (not a blank context)
        canvas = _pixels(page.locator("#meshes .gl-container canvas").first.screenshot())
        assert canvas.std() > 10
        page.locator("#meshes .updatemenu-button", has_text="truth only").click()
        page.wait_for_timeout(800)
        only = _pixels(page.locator("#meshes").screenshot())
        assert np.abs(only - shots["meshes"]).sum(-1).astype(bool).mean() > 0.02
        page.locator("#meshes .updatemenu-button", has_text="opacity 0.3").click()
        page.wait_for_timeout(800)
        faint = _pixels(page.locator("#meshes").screenshot())
        assert np.abs(faint - only).sum(-1).astype(bool).mean() > 0.01
        # the slider: a step away from the middle slice shows another picture
        page.locator("#slices .slider-rail-touch-rect").first.click(position={"x": 12, "y": 20})
        page.wait_for_timeout(800)
        moved = _pixels(page.locator("#slices").screenshot())
        assert np.abs(moved - shots["slices"]).sum(-1).astype(bool).mean() > 0.01
        assert not errors, errors
        browser.close()
