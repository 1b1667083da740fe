"""``python -m agents.benchmark``: the command of agents.tools.benchmark (see its docstring)."""

import sys

from agents.tools.benchmark import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
