"""Calls one function of a student's Python file, in a process of its own (core.grading).

Run as ``python -I grading_sandbox.py MEMORY_BYTES CPU_SECONDS`` with a JSON request on stdin:
``{"file": ..., "function": ..., "args": [...]}``. Before the student's file is imported the
process limits itself (``resource.setrlimit``): address space ``MEMORY_BYTES``, CPU time
``CPU_SECONDS``, no file written (``RLIMIT_FSIZE`` 0), no new process (``RLIMIT_NPROC`` 0).
What the function prints goes to stderr; the last stdout line is ``{"result": ...}`` (JSON).
A raising function exits with status 1 and its traceback's last lines on stderr.

This file imports only the standard library, and nothing of navlab: it is run by path, in
isolated mode, from an empty temporary folder.
"""

from __future__ import annotations

import importlib.util
import json
import resource
import sys
import traceback

MAX_REQUEST_BYTES = 16 * 1024 * 1024


def limit(memory_bytes: int, cpu_s: int) -> None:
    """Lower this process's limits (they can only go down from here)."""
    resource.setrlimit(resource.RLIMIT_AS, (memory_bytes, memory_bytes))
    resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))
    resource.setrlimit(resource.RLIMIT_NPROC, (0, 0))


def main(argv: list[str]) -> int:
    memory_bytes, cpu_s = int(argv[1]), int(argv[2])
    request = json.loads(sys.stdin.read(MAX_REQUEST_BYTES))
    out = sys.stdout
    sys.stdout = sys.stderr  # the student's prints cannot forge the answer
    limit(memory_bytes, cpu_s)
    try:
        spec = importlib.util.spec_from_file_location("submission", request["file"])
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot import {request['file']}")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        function = getattr(module, request["function"], None)
        if not callable(function):
            raise AttributeError(f"the file defines no function {request['function']}()")
        result = function(*request["args"])
        text = json.dumps({"result": result}, allow_nan=False, default=_plain)
    except MemoryError:
        print("MemoryError: over the memory limit", file=sys.stderr)
        return 1
    except BaseException:  # noqa: BLE001 - the student's error, reported
        lines = traceback.format_exc().strip().splitlines()
        print("\n".join(lines[-6:]), file=sys.stderr)
        return 1
    out.write(text + "\n")
    out.flush()
    return 0


def _plain(value):
    """numpy scalars and arrays, tuples: as JSON numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a number or a list")


if __name__ == "__main__":
    sys.exit(main(sys.argv))
