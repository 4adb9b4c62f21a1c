"""report.html and summary.html in a real browser (headless Chromium, Debian's package; CI
installs it): no console error, nothing requested outside the file, the 3-D view animates, and
nothing wider than the screen at 1280 px or 390 px except inside the boxes that scroll."""

from __future__ import annotations

from pathlib import Path

import pytest
from browser import CANVAS_JS, OVERFLOW_JS, Browser, find_chromium

from dancebench.cli import main
from dancebench.data import clips

CHROMIUM = find_chromium()
pytestmark = [
    pytest.mark.skipif(CHROMIUM is None,
                       reason="no Chromium installed (apt-get install -y chromium; CI does)"),
    pytest.mark.slow,  # the slow set: a run, a sweep and a browser, end to end
]  # fmt: skip
SHORT = next(c for c in clips() if "05_03" in c.name)
WIDTHS = (1280, 390)


@pytest.fixture(scope="module")
def pages(tmp_path_factory) -> dict[str, Path]:
    """One short run (two engines, both modes) and a one-case sweep."""
    base = tmp_path_factory.mktemp("pages")
    run = base / "run"
    assert main(["run", "--mocap", str(SHORT), "--backends", "mujoco,pybullet", "--out",
                 str(run), "--quiet"]) == 0  # fmt: skip
    sweep = base / "sweep"
    assert main(["sweep", "--clips", SHORT.stem, "--seeds", "0", "--mode", "kinematic",
                 "--backends", "mujoco", "--workers", "1", "--out", str(sweep),
                 "--quiet"]) == 0  # fmt: skip
    return {"report": run / "report.html", "summary": sweep / "summary.html"}


@pytest.fixture(scope="module")
def browser():
    with Browser(CHROMIUM) as chromium:
        yield chromium


def _local_only(page: Path, requests: list[str]) -> list[str]:
    own = page.resolve().as_uri()
    return [u for u in requests if u != own and not u.startswith("data:")]


@pytest.mark.parametrize("name", ["report", "summary"])
@pytest.mark.parametrize("width", WIDTHS)
def test_page_is_clean_self_contained_and_fits(browser, pages, name, width, tmp_path):
    page = pages[name]
    browser.events.clear()
    browser.open(page, width)
    browser.drain(0.3)
    assert browser.errors() == []
    assert _local_only(page, browser.requests()) == []
    fit = browser.evaluate(OVERFLOW_JS)
    assert fit["outside"] == [] and fit["scrollWidth"] <= fit["width"], fit
    browser.screenshot(tmp_path / f"{name}-{width}.png")  # kept by pytest for a look
    if width == 390:
        # the wide tables scroll inside their box, and say so
        cues = browser.evaluate(
            "Array.from(document.querySelectorAll('.table-wrap.scrolls'))"
            ".map(b => getComputedStyle(b.nextElementSibling).display)"
        )
        assert cues and all(display == "block" for display in cues)


def test_the_report_s_3d_view_plays(browser, pages):
    browser.events.clear()
    browser.open(pages["report"], 1280)
    panels = browser.evaluate("document.querySelectorAll('#nao-player canvas').length")
    assert panels == 3  # commanded, mujoco, pybullet
    first = browser.evaluate(CANVAS_JS)
    browser.drain(1.0)
    second = browser.evaluate(CANVAS_JS)
    assert len(first) == len(second) == 3
    assert all(a != b for a, b in zip(first, second, strict=True))
    clock = browser.evaluate("document.querySelector('#nao-player .clock').textContent")
    assert clock.endswith(" s") and float(clock.split()[0]) > 0.5
    ticks = browser.evaluate("document.querySelectorAll('#nao-player .tick:not(.fall)').length")
    assert ticks > 5  # the key-poses on the timeline
    # pause stops it; the scrubber moves it
    browser.evaluate("document.querySelector('#nao-player button').click()")
    paused = browser.evaluate(CANVAS_JS)
    browser.drain(0.5)
    assert browser.evaluate(CANVAS_JS) == paused
    browser.evaluate(
        "(() => { const s = document.querySelector('#nao-player input');"
        " s.value = '3'; s.dispatchEvent(new Event('input')); })()"
    )
    assert browser.evaluate(CANVAS_JS) != paused
    assert browser.errors() == []
