"""``python -m mjx_push.fidelity`` (= ``mjx-push fidelity``): ``mjx_push.tools.fidelity`` under its documented name."""

from mjx_push.tools.fidelity import *  # noqa: F403
from mjx_push.tools.fidelity import __all__, main  # noqa: F401

if __name__ == "__main__":
    main()
