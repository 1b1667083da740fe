"""The command-line tools, commands of ``mjx-push`` (agents/__main__.py)."""
