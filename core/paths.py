"""Where the project's data folders live (trees/, urdf/, maps/, scenarios/, static/)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TREES = ROOT / "trees"
URDF = ROOT / "urdf"
MAPS = ROOT / "maps"
SCENARIOS = ROOT / "scenarios"
STATIC = ROOT / "static"
