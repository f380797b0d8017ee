"""``python -m app [ARGS]`` is ``navlab serve [ARGS]`` (``python -m app COMMAND ...`` also works)."""

import sys

from app.cli import SUBCOMMANDS, main


def run() -> int:
    """``navlab serve`` unless the first argument names a subcommand."""
    argv = sys.argv[1:]
    if not argv or argv[0] not in SUBCOMMANDS:
        argv = ["serve", *argv]
    return main(argv)


if __name__ == "__main__":  # a spawned worker process imports this module again
    sys.exit(run())
