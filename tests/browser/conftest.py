"""Playwright fixtures: one in-process workbench and one headless Chromium page per module.

Debian's /usr/bin/chromium is driven by Playwright for Python (no ``playwright install``).
WebGL runs on SwiftShader, which needs ``--enable-unsafe-swiftshader`` (viser.md §0, §2.1)."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Iterator

import pytest

from app.server import Workbench
from core.session import Session

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1400, "height": 900}
HIDE_SWIFTSHADER_TOAST = "#webgl-software-rendering{display:none !important}"


@pytest.fixture(scope="module")
def workbench() -> Iterator[Workbench]:
    """The default lab on a free port, running at 1× in its loop thread."""
    wb = Workbench(Session(), port=0)
    wb.start()
    try:
        yield wb
    finally:
        wb.stop()


@pytest.fixture(scope="module")
def browser_context():
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (make chromium, or "
                    "apt-get install chromium chromium-driver)")
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="navlab-chromium-")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS,
            viewport=VIEWPORT)
        try:
            yield context
        finally:
            context.close()
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def page(workbench: Workbench, browser_context):
    """The workbench page, connected, with the robot node already in the three.js scene."""
    page = browser_context.new_page()
    page.goto(workbench.url.replace("localhost", "127.0.0.1"))
    page.add_style_tag(content=HIDE_SWIFTSHADER_TOAST)
    page.wait_for_function("() => !document.body.innerText.includes('Connecting...')",
                           timeout=30_000)
    page.wait_for_function("() => window.__viserMutable?.nodeRefFromName?.['/robot'] !== undefined",
                           timeout=30_000)
    yield page
    page.close()
