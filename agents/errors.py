"""A mistake in what the user gave (``agents.tools.cli.run`` and train.py answer it with one ``error:``
line); any other ValueError is a bug and keeps its traceback."""

from __future__ import annotations


class UsageError(ValueError):
    """A user's input is wrong; the message names the argument and what is allowed."""
