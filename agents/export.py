"""``python -m agents.export``: the command of agents.tools.export (see its docstring)."""

import sys

from agents.tools.export import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
