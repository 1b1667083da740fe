"""How a tool's ``main(argv)`` runs as a command of ``mjx-push`` (agents/__main__.py): a mistake in what
the user gave (a path that is not a run, a seed index the run does not have, a config value) is one
line on stderr and exit code 2, not a traceback."""

from __future__ import annotations

import sys

from agents.errors import UsageError


def run(main, argv=None) -> int:
    """Call ``main(argv)``; its UsageError (a path that is not a run, a seed index out of range, a config
    that does not validate) and FileNotFoundError become ``error: <message>`` and exit code 2. Any other
    exception, a ValueError from deep in JAX included, propagates with its traceback. Returns main's exit
    code (0 when it returns None)."""
    try:
        return int(main(argv) or 0)
    except (UsageError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
