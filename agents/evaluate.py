"""``python -m agents.evaluate``: the command of agents.tools.evaluate (see its docstring)."""

import sys

from agents.tools.evaluate import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
