"""navlab's navigation engine: pure Python + numpy; never imports viser or app.

``from core import Session`` is the headless entry point (core.session.Session).
"""

from typing import Any


def __getattr__(name: str) -> Any:  # lazy: ``import core.paths`` does not build the engine
    if name == "Session":
        from core.session import Session
        return Session
    raise AttributeError(f"module 'core' has no attribute {name!r}")


__all__ = ["Session"]
