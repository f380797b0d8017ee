"""Page-wide CSS that makes the page cheaper to composite in software WebGL.

Chromium composites the page in the GPU process, and with SwiftShader every composited
layer is paid in CPU at every frame the 3D view draws. viser puts a 2D overlay canvas (the
rect-select rectangle) over the whole 3D view, absolutely positioned above it; while idle it
is 0 × 0 pixels and draws nothing, but its box overlaps the WebGL canvas, so Chromium
squashes it with the control panel into one layer the size of the window, which is then
blended over the 3D view at every frame. Made invisible while it is 0 × 0 (``visibility``,
so its box stays where it was for whoever locates the first canvas), that layer shrinks to
the panel (1400 × 900 → 497 × 900 at 1400 × 900; ``bench/page.py --attribute``: 93-101 →
60 GPU-process ms a frame with the scene hidden, on a loaded machine). navlab registers no
rect-select callbacks, so nothing it shows is lost.
"""

from __future__ import annotations

import viser

PAGE_CSS = 'canvas[width="0"][height="0"]{visibility:hidden !important}'


def add_page_style(gui: viser.GuiApi) -> viser.GuiHtmlHandle:
    """Add :data:`PAGE_CSS` to the page (an HTML element holding only a style sheet)."""
    return gui.add_html(f"<style>{PAGE_CSS}</style>")
