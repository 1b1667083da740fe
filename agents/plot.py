"""``python -m agents.plot``: the command of agents.tools.plot (see its docstring)."""

import sys

from agents.tools.plot import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
