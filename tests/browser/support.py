"""Helpers shared by the browser tests."""

from __future__ import annotations

import time

import pytest


def poll(predicate, timeout: float = 15.0, interval: float = 0.1):
    """Wait until ``predicate()`` is truthy; return its value (fail on timeout)."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {predicate.__doc__ or predicate}")
        time.sleep(interval)
