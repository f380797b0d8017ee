"""Press-drag on the floor, as RViz's 2D Goal Pose / 2D Pose Estimate tools: shared by the Nav
and Localization tabs.

A panel that mixes in :class:`FloorDragTool` gets an invisible surface over the floor (shown
while one of its tools is active) whose drags become ``apply_tool(start, end)``: the press point
is the position, the drag the heading (``end`` None for a drag shorter than ``MIN_DRAG``). Every
point from the browser is checked — finite, on the surface — before anything is posted.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from app import nav_overlays as ov

SURFACE_MARGIN = 3.0      # m around the world's bounds
MIN_DRAG = 0.08           # m; a shorter drag counts as a click


def finite_vector(values: Any, what: str, size: int = 3) -> tuple[float, ...]:
    """``values`` as ``size`` finite floats; ValueError naming ``what`` otherwise."""
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f"{what} is not {size} numbers: {str(values)[:80]}") from None
    if len(out) != size:
        raise ValueError(f"{what} has {len(out)} numbers, expected {size}")
    if not all(math.isfinite(v) for v in out):
        shown = ", ".join(f"{v:g}" for v in out)
        raise ValueError(f"{what} ({shown}) is not finite: nothing was sent")
    return out


class FloorDragTool:
    """Mixin for a panel with ``server``, ``overlays`` (NavOverlays), ``_bounds`` (x0, y0, x1,
    y1), ``_surface`` (None at first), ``_drag_start``, ``apply_tool(start, end)`` and
    ``refuse(reason, client)``; the panel names its surface with ``surface_name`` and
    ``surface_z`` (under the floor grid)."""

    surface_name: str
    surface_z: float

    def _show_surface(self, shown: bool) -> None:
        """Add the invisible drag surface (a floor tool is active) or remove it (Orbit)."""
        if not shown and self._surface is not None:
            self._surface.remove()
            self._surface = None
        elif shown and self._surface is None:
            self._surface = self._add_surface()

    def _add_surface(self) -> viser.MeshHandle:
        x0, y0, x1, y1 = self._bounds
        m, z = SURFACE_MARGIN, self.surface_z
        vertices = np.array([(x0 - m, y0 - m, z), (x1 + m, y0 - m, z),
                             (x1 + m, y1 + m, z), (x0 - m, y1 + m, z)], dtype=np.float32)
        faces = np.array([(0, 1, 2), (0, 2, 3)], dtype=np.uint32)
        surface = self.server.scene.add_mesh_simple(
            self.surface_name, vertices, faces, color=(255, 255, 255), opacity=0.0, side="double",
            cast_shadow=False, receive_shadow=False)
        surface.on_drag("left")(self._on_drag)
        return surface

    async def _on_drag(self, event: viser.SceneNodeDragEvent) -> None:
        try:
            eye = finite_vector(event.client.camera.position, "the camera position")
            if event.phase == "start":
                start = finite_vector(event.start_position, "the press point")
                self._drag_start = ov.floor_point_through(eye, start)
                if self._drag_start is not None:
                    self.overlays.show_preview(self._drag_start, None)
                return
            start = self._drag_start
            end = ov.floor_point_through(eye, finite_vector(event.end_position, "the pointer"))
            if start is None or end is None:
                return
            yaw = ov.heading(start, end, MIN_DRAG)
            if event.phase == "update":
                self.overlays.show_preview(start, yaw)
                return
            self._drag_start = None  # "end"
            self.overlays.hide_preview()
            self.apply_tool(start, end if yaw is not None else None)
        except ValueError as exc:
            self._drag_start = None
            self.overlays.hide_preview()
            self.refuse(str(exc), event.client)

    def check_point(self, point: tuple[float, float], what: str) -> tuple[float, float]:
        """``point`` if it is finite and on the tool surface; else ValueError saying why."""
        x, y = finite_vector(point, what, size=2)
        x0, y0, x1, y1 = self._bounds
        m = SURFACE_MARGIN
        if not (x0 - m <= x <= x1 + m and y0 - m <= y <= y1 + m):
            raise ValueError(f"{what} ({x:.6g}, {y:.6g}) is off the floor "
                             f"(x {x0 - m:g} to {x1 + m:g}, y {y0 - m:g} to {y1 + m:g} m)")
        return x, y
