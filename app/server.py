"""The workbench: a viser server showing one Session, with its loop thread and panels.

    >>> from core.session import Session
    >>> wb = Workbench(Session(), port=0)   # port 0: any free port (tests)
    >>> wb.start(); print(wb.url)
    >>> wb.stop()

Only the page itself may connect (its own Origin, see app.security), with a token in the
URL when the server listens on more than this machine, and every message it sends is
screened against what the page offered (app.message_gate).
"""

from __future__ import annotations

import html
from typing import Callable, Sequence

import viser

from core.session import Session
from core.validate import CommandError

from app.bt_panel import BtPanel
from app.camera_view import CameraControls
from app.drive_panel import DrivePanel
from app.ekf_panel import EkfPanel
from app.lessons_panel import LessonsPanel, LessonsState
from app.localization_panel import LocalizationPanel
from app.map_panel import MapPanel
from app.message_gate import Limits, MessageGate
from app.nav_overlays import NavOverlays
from app.nav_panel import NavPanel
from app.params_panel import ParamsPanel
from app.page_style import add_page_style
from app.scene import SceneView
from app.security import (HandshakeGuard, is_loopback, new_token, page_url,
                          normalize_origin, start_viser)
from app.sim_loop import SimLoop
from app.sim_panel import SimPanel, StatusLine, shipped_scenarios
from app.tf_panel import TfPanel

PANEL_WIDTH_PX = 470  # room for the TF table's four columns


class Workbench:
    """The page for ``session``: the 3D scene, the TF / Drive / Sim / BT / Nav / Params tabs
    and a status line.

    ``allow_origins``: more origins whose pages may connect (``navlab serve --allow-origin``).
    ``require_token``: None (the default) requires one when ``host`` is not a loopback
    address; the token is random unless given, and :attr:`url` carries it.
    """

    def __init__(self, session: Session, host: str = "127.0.0.1", port: int = 8080, *,
                 speed: float = 1.0, verbose: bool = False, allow_origins: Sequence[str] = (),
                 require_token: bool | None = None, token: str | None = None,
                 limits: Limits = Limits()) -> None:
        self.session = session
        self.host = host
        if require_token is None:
            require_token = not is_loopback(host)
        self.token = (token or new_token()) if require_token else None
        self.guard = HandshakeGuard(host, tuple(normalize_origin(o) for o in allow_origins),
                                    self.token)
        self.gate = MessageGate(limits)
        self.server = start_viser(self.guard, self.gate.wrap_handler, host=host, port=port,
                                  label="navlab", verbose=verbose)
        self.gate.bind(self.server)
        self.server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False,
                                        show_share_button=False,  # no public tunnel
                                        brand_color=(30, 96, 160))
        self.server.gui.main_panel.dock_right()
        self.server.gui.main_panel.set_width(PANEL_WIDTH_PX)
        self.loop = SimLoop(session, speed=speed)
        with self.loop.lock:
            self._build()

    def _build(self) -> None:
        """Every widget and scene node for ``self.session`` (again after a scenario switch)."""
        gui, session = self.server.gui, self.session
        self.loop.refreshers.clear()  # panels that refresh themselves add theirs again
        self.scene = SceneView(self.server, session)
        self.status = StatusLine(gui, self.loop)
        self.camera = CameraControls(gui, self.server, session)
        tabs = gui.add_tab_group()
        with tabs.add_tab("TF", viser.Icon.AXIS_X):
            self.tf_panel = TfPanel(gui, self.scene, session)
        with tabs.add_tab("Drive", viser.Icon.STEERING_WHEEL):
            self.drive_panel = DrivePanel(gui, self.loop)
        with tabs.add_tab("Sim", viser.Icon.PLAYER_PLAY):
            self.sim_panel = SimPanel(gui, self.loop, self.scene, self.switch_scenario)
        with tabs.add_tab("BT", viser.Icon.BINARY_TREE):
            self.bt_panel = BtPanel(gui, self.loop)
        with tabs.add_tab("Nav", viser.Icon.NAVIGATION):
            self.nav_overlays = NavOverlays(self.server)
            self.nav_panel = NavPanel(gui, self.server, self.loop, self.nav_overlays)
        with tabs.add_tab("Localization", viser.Icon.CURRENT_LOCATION):  # refreshes itself
            self.localization_panel = LocalizationPanel(gui, self.server, self.loop,
                                                        self.nav_overlays, self.nav_panel)
        with tabs.add_tab("Params", viser.Icon.ADJUSTMENTS_HORIZONTAL):
            self.params_panel = ParamsPanel(gui, self.loop, self.gate)
        with tabs.add_tab("EKF", viser.Icon.CHART_LINE):
            self.ekf_panel = EkfPanel(gui, self.loop, self.server.scene)  # trails, ellipse
        with tabs.add_tab("Map", viser.Icon.MAP):
            self.map_panel = MapPanel(gui, self.server, self.loop, self.scene, self.switch_to)
        with tabs.add_tab("Lessons", viser.Icon.SCHOOL):  # its state outlives a page rebuild
            self.lessons_state = getattr(self, "lessons_state", None) or LessonsState()
            self.lessons_panel = LessonsPanel(gui, self.loop, self.switch_to, self.lessons_state)
        add_page_style(gui)  # cheaper compositing in software WebGL (app/page_style.py)
        self.loop.refreshers.append(self._refresh)

    def _refresh(self, session: Session) -> None:
        with self.server.atomic():
            self.scene.refresh(session)
            self.camera.refresh(self.scene.robot_pose)
            self.tf_panel.refresh(session)
            self.drive_panel.refresh(session)
            self.bt_panel.refresh(session)
            self.nav_overlays.refresh(session)
            self.nav_panel.refresh(session)
            self.params_panel.refresh(session)
            self.ekf_panel.refresh(session)
            self.map_panel.refresh(session)
            self.status.refresh(session)

    def switch_scenario(self, file_name: str) -> None:
        """Restart on the shipped scenario ``scenarios/<file_name>``: the new Session is
        built on the loop thread between two steps, then the page is rebuilt for it. A file
        that fails to load leaves the running session as it was and says why in the Sim tab."""
        options = shipped_scenarios()
        if file_name not in options:
            raise CommandError(f"switch_scenario: {file_name!r} is not a shipped scenario; "
                               f"one of {', '.join(options)}")
        path = options[file_name]
        self.sim_panel.scenario_note.content = f"<small>loading {html.escape(file_name)}…</small>"
        self.loop.replace_session(lambda: Session(path),
                                  lambda new, error: self._switched(file_name, new, error))

    def switch_to(self, label: str, build: Callable[[], Session]) -> None:
        """Restart on the Session ``build()`` makes (on the loop thread, as switch_scenario),
        e.g. the Map tab's AMCL on the map just saved; ``label`` names it in the Sim tab."""
        self.sim_panel.scenario_note.content = f"<small>loading {html.escape(label)}…</small>"
        self.loop.replace_session(build, lambda new, error: self._switched(label, new, error))

    def _switched(self, file_name: str, new: Session | None, error: Exception | None) -> None:
        """On the loop thread, holding its lock: rebuild the page, or show the error."""
        if new is None:
            self.sim_panel.scenario_note.content = (
                f'<span style="color:#c0392b">{html.escape(file_name)} did not load, the '
                f'running scenario goes on: {html.escape(type(error).__name__)}: '
                f'{html.escape(str(error))}</span>')
            return
        self.session = new
        self.server.gui.reset()
        self.server.scene.reset()
        self.server.scene._scene_pointer_cb.clear()  # the old Nav tab's floor-click handler
        self._build()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return page_url(self.host, self.port, self.token)

    def start(self) -> None:
        """Start the session loop thread (the web server is already listening)."""
        self.loop.start()

    def stop(self) -> None:
        """Stop the loop and the web server."""
        self.loop.stop()
        self.server.stop()

    def set_speed(self, speed: float) -> None:
        """0 pauses, ``math.inf`` runs as fast as possible."""
        self.loop.set_speed(speed)

