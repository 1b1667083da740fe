"""A mistake in what the user gave, told in one ``error:`` line; any other ValueError keeps its traceback."""

from __future__ import annotations


class UsageError(ValueError):
    """A user's input is wrong; the message names the argument and what is allowed."""
