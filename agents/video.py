"""``python -m agents.video``: the command of agents.tools.video (see its docstring)."""

import sys

from agents.tools.video import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
