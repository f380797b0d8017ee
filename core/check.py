"""``navlab check``: validate navlab's and ROS 2's files without running them.

Each file is recognised by its content and checked by the reader the session itself uses, so
a file that passes here loads there:

* behavior trees (XML whose root is ``<root>``): parsed and built in full against the
  bt_navigator's node library (Nav2's nodes), every diagnostic with file:line:column;
* URDFs (XML whose root is ``<robot>``): core.robot_description;
* map_server map YAML (a mapping with ``image``): core.io.map_server, the image included;
* world descriptions (a mapping with ``objects``): core.sim.world;
* ROS 2 parameter files (blocks with ``ros__parameters``: Nav2, robot_localization's EKF /
  UKF, nav2_amcl, slam_toolbox): read, then set on a session's nodes through the parameter
  system (types, ranges, the nodes' own rules); a name a node does not declare is a problem
  when it looks like a typo of a declared one (file:line and the closest name), otherwise a
  note (Nav2 ignores undeclared names; its full files name features navlab lacks), and with
  ``strict`` always a problem; nodes navlab does not run are noted;
* scenarios (any other mapping): the file, then a session built from it (its maps, robot,
  parameter files and overrides), then its task's tree.

:func:`check_file` returns :class:`Finding` s; ``problem`` ones make ``navlab check`` fail.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from core.io.yaml_files import YamlFileError, YamlMap, load_yaml_with_lines

MAX_XML_SNIFF = 4096
MAX_TYPO_EDITS = 2  # an undeclared name this few edits from a declared one is a typo
ROS_PARAMETERS = "ros__parameters"


@dataclass(frozen=True)
class Finding:
    """One thing ``navlab check`` says about a file; the text starts with file:line."""

    text: str
    problem: bool = True  # False: a note (a warning that does not fail the check)


@dataclass(frozen=True)
class FileReport:
    path: Path
    kind: str  # tree | urdf | map | world | parameters | scenario | unknown
    findings: list[Finding]

    @property
    def ok(self) -> bool:
        return not any(f.problem for f in self.findings)


class _Sessions:
    """Sessions built on demand to check parameter files and trees against (one per setup)."""

    def __init__(self, strict: bool = False) -> None:
        self._built: dict[tuple[str, str], Any] = {}
        self.strict = strict

    def get(self, localization: str = "amcl", odometry: str = "ekf"):
        key = (localization, odometry)
        if key not in self._built:
            from core import paths
            from core.session import Session

            data: dict[str, Any] = {"people": False, "localization": localization,
                                    "odometry": odometry, "world": str(paths.MAPS / "lab_world.yaml"),
                                    "map": None if localization == "slam" else str(paths.MAPS / "lab.yaml")}
            if localization == "amcl":
                data["parameters"] = {"amcl": {"set_initial_pose": True,
                                               "initial_pose": {"x": 1.45, "y": 1.0, "yaw": 1.57}}}
            self._built[key] = Session(data)
        return self._built[key]


def check_files(files: list[str | Path], strict: bool = False) -> list[FileReport]:
    """Check each file in turn (the check sessions are shared between them); ``strict``:
    every undeclared parameter name is a problem."""
    sessions = _Sessions(strict)
    return [check_file(f, sessions) for f in files]


def check_file(path: str | Path, sessions: _Sessions | None = None) -> FileReport:
    """What is wrong with ``path`` (nothing: ``report.ok``)."""
    path = Path(path)
    sessions = sessions or _Sessions()
    if not path.is_file():
        return FileReport(path, "unknown", [Finding(f"{path}: no such file")])
    kind, data, findings = _classify(path)
    if kind in _CHECKS:
        try:
            findings += _CHECKS[kind](path, data, sessions)
        except Exception as exc:  # noqa: BLE001 - every reader's error names file and line
            findings.append(Finding(_located(path, exc)))
    return FileReport(path, kind, findings)


def _classify(path: Path) -> tuple[str, Any, list[Finding]]:
    suffix = path.suffix.lower()
    if suffix in (".xml", ".urdf"):
        try:
            head = path.open("rb").read(MAX_XML_SNIFF).decode("utf-8", errors="replace")
        except OSError as exc:
            return "unknown", None, [Finding(f"{path}: cannot read: {exc.strerror or exc}")]
        body = re.sub(r"<\?.*?\?>|<!--.*?-->", "", head, flags=re.S)
        root = re.search(r"<\s*([A-Za-z_][\w.-]*)", body)
        return ("urdf" if root and root.group(1) == "robot" else "tree"), None, []
    if suffix in (".yaml", ".yml"):
        warnings: list[str] = []
        try:
            data = load_yaml_with_lines(path, warnings, "YAML file")
        except YamlFileError as exc:
            return "unknown", None, [Finding(str(exc))]
        notes = [Finding(w, problem=False) for w in warnings]
        if isinstance(data, YamlMap):
            if "image" in data:
                return "map", data, notes
            if "objects" in data:
                return "world", data, notes
            if _has_ros_parameters(data):
                return "parameters", data, notes
            from core.scenario import ScenarioFile

            if data and not any(str(k) in ScenarioFile.model_fields for k in data):
                return "unknown", None, notes + [Finding(
                    f"{path}:{data.line or 1}: not a file navlab checks: no map_server 'image', "
                    f"no world 'objects', no 'ros__parameters', no scenario field")]
        return "scenario", data, notes
    return "unknown", None, [Finding(f"{path}: not a file navlab checks (behavior tree or URDF "
                                     f".xml, map / world / parameter / scenario .yaml)")]


def _has_ros_parameters(data: Any, depth: int = 0) -> bool:
    if not isinstance(data, dict) or depth > 8:
        return False
    return ROS_PARAMETERS in data or any(_has_ros_parameters(v, depth + 1) for v in data.values())


def _located(path: Path, exc: Exception) -> str:
    text = str(exc)
    return text if str(path) in text or text.startswith(str(path.resolve())) else f"{path}: {text}"


# --- one check per kind ------------------------------------------------------------------------


def _check_tree(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.bt import BTError

    try:
        sessions.get().bt_navigator.host.load_file(path)
    except BTError as exc:
        return [Finding(str(d)) for d in exc.diagnostics] + (
            [Finding(f"{path}: and {exc.more} more problems")] if exc.more else [])
    return []


def _check_urdf(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.robot_description import load_robot_description

    load_robot_description(path)
    return []


def _check_map(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.io.map_server import load_map

    warnings: list[str] = []
    load_map(path, warnings=warnings)
    return [Finding(w, problem=False) for w in warnings]


def _check_world(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.sim.world import load_world

    warnings: list[str] = []
    load_world(path, warnings)
    return [Finding(w, problem=False) for w in warnings]


def _check_parameters(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.io.params import load_params, parameters_for
    from core.scenario import LOCALIZATION_MODES

    sets = load_params(path)
    text = path.read_text(encoding="utf-8", errors="replace")
    localization = "slam" if "slam_toolbox" in text and "slam" in LOCALIZATION_MODES else "amcl"
    odometry = "ukf" if "ukf_filter_node" in text else "ekf"
    session = sessions.get(localization, odometry)
    registry = session.parameters
    findings: list[Finding] = []
    for fqn in registry.list_nodes():
        block = parameters_for(sets, fqn)
        if not len(block):
            continue
        node = registry.node(fqn)
        for name in block.names():
            if not node.has_parameter(name):
                close = _close(name, node.list_parameters())
                typo = bool(close) and _edits(name, close) <= MAX_TYPO_EDITS
                findings.append(Finding(
                    f"{block.where(name)}: node '{fqn}' has no parameter '{name}'"
                    + (f" (did you mean '{close}'?)" if close else "")
                    + ("" if typo or sessions.strict else "; ignored, as Nav2 ignores it"),
                    problem=typo or sessions.strict))
        declared = {n: block[n] for n in block.names() if node.has_parameter(n)
                    and not node.describe_parameter(n).read_only}  # read-only: at build time
        if not declared or node.set_parameters_atomically(declared).successful:
            continue
        for name, value in declared.items():  # which ones: each on its own
            result = node.set_parameters({name: value})[0]
            if not result.successful:
                findings.append(Finding(f"{block.where(name)}: {fqn}: {result.reason}"))
        if not any(f.problem for f in findings):
            findings.append(Finding(f"{path}: node '{fqn}' refuses the file's values together: "
                                    f"{node.set_parameters_atomically(declared).reason}"))
    findings += _build_check(path, localization, odometry, findings)
    known = set(registry.list_nodes())
    for name in sorted(sets):
        if "*" not in name and name not in known:
            block = sets[name]
            first = min(block.names(), key=lambda n: block.lines.get(n, 0), default=None)
            findings.append(Finding(f"{block.where(first)}: node '{name}' is not one navlab runs "
                                    f"(in this setup); not checked", problem=False))
    return findings


def _build_check(path: Path, localization: str, odometry: str, found: list[Finding]) -> list[Finding]:
    """A session built with the file as it would be at launch: read-only parameters and the
    nodes' construction rules (its first error, if not already found)."""
    from core import paths
    from core.session import Session

    data: dict[str, Any] = {"people": False, "localization": localization, "odometry": odometry,
                            "world": str(paths.MAPS / "lab_world.yaml"),
                            "map": None if localization == "slam" else str(paths.MAPS / "lab.yaml")}
    text = path.read_text(encoding="utf-8", errors="replace")
    if "ekf_filter_node" in text or "ukf_filter_node" in text:
        data["ekf"] = str(path)
    else:
        data["parameter_files"] = [str(path)]
    try:
        Session(data)
    except Exception as exc:  # noqa: BLE001 - the readers' errors name file and line
        message = _located(path, exc)
        head = re.match(r"\S+:\d+:", message)
        if not any(head and f.text.startswith(head.group(0)) for f in found):
            return [Finding(message)]
    return []


def _close(name: str, known: list[str]) -> str:
    """The declared name closest to ``name`` ("" if none is close)."""
    import difflib

    close = difflib.get_close_matches(name, known, n=1, cutoff=0.7)
    return close[0] if close else ""


def _edits(a: str, b: str, limit: int = 200) -> int:
    """Levenshtein distance of ``a`` and ``b`` (insertions, deletions, substitutions; names
    past ``limit`` characters count as far apart)."""
    if max(len(a), len(b)) > limit:
        return limit
    row = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        prev, row[0] = row[0], i
        for j, cb in enumerate(b, 1):
            prev, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, prev + (ca != cb))
    return row[-1]


def _check_scenario(path: Path, data: Any, sessions: _Sessions) -> list[Finding]:
    from core.bt import BTError
    from core.session import Session

    session = Session(path)
    findings = [Finding(w, problem=False) for w in session.warnings]
    tree = getattr(session.scenario.task, "tree", None)
    if tree is not None:
        try:
            session.bt_navigator.host.load_file(tree)
        except BTError as exc:
            where = session.scenario.where("task")
            findings += [Finding(f"{where}: tree: {d}") for d in exc.diagnostics]
    return findings


_CHECKS: dict[str, Callable[[Path, Any, _Sessions], list[Finding]]] = {
    "tree": _check_tree, "urdf": _check_urdf, "map": _check_map, "world": _check_world,
    "parameters": _check_parameters, "scenario": _check_scenario}
