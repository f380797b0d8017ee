"""``python -m app [ARGS]`` is ``navlab serve [ARGS]`` (``python -m app COMMAND ...`` also works)."""

import sys

from app.cli import SUBCOMMANDS, main

argv = sys.argv[1:]
if not argv or argv[0] not in SUBCOMMANDS:
    argv = ["serve", *argv]
sys.exit(main(argv))
