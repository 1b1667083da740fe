"""``python -m agents.table2``: the command of agents.tools.table2 (see its docstring)."""

import sys

from agents.tools.table2 import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
