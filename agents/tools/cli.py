"""How a tool's ``main(argv)`` runs as a command of ``mjx-push``: a mistake in what the user gave is one line
on stderr and exit code 2, not a traceback."""

from __future__ import annotations

import sys

from agents.errors import UsageError


def run(main, argv=None) -> int:
    """``main(argv)``'s exit code (0 for None); its UsageError and FileNotFoundError become ``error: <message>``
    and exit code 2, any other exception (a ValueError from JAX too) keeps its traceback."""
    try:
        return int(main(argv) or 0)
    except (UsageError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
