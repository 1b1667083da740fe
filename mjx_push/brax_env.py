"""``mjx_push.interop.brax_env`` under its documented name: ``import mjx_push.brax_env`` registers the envs in Brax."""

from mjx_push.interop.brax_env import *  # noqa: F403
from mjx_push.interop.brax_env import __all__  # noqa: F401
