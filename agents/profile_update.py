"""``python -m agents.profile_update``: the command of agents.tools.profile_update (see its docstring)."""

import sys

from agents.tools.profile_update import main

if __name__ == "__main__":
    from agents.tools.cli import run

    sys.exit(run(main))
