"""anc: the autonomous neural controller of O. Chang's coconut-dance worm robot."""

__version__ = "0.3.0"

from anc_cli.envs import register as _register_env  # noqa: E402  (needs no other module)

_register_env()  # gym.make("anc/CoconutDance-v0", ...) once anc_cli is imported
