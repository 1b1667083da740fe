"""The one exception type for a mistake in what the user gave a tool (a path that is not a run, a
seed index the run does not have, a stored config that no longer validates). ``agents.tools.cli.run`` turns
it into one ``error:`` line; any other ValueError is a bug and keeps its traceback."""

from __future__ import annotations


class UsageError(ValueError):
    """A user's input is wrong; the message names the argument and what is allowed."""
