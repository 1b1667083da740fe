"""``mjx_push.interop.sb3`` under its documented name: ``from mjx_push.sb3 import make_sb3_vec_env``."""

from mjx_push.interop.sb3 import *  # noqa: F403
from mjx_push.interop.sb3 import __all__  # noqa: F401
