"""anc: the autonomous neural controller of O. Chang's coconut-dance worm robot."""

__version__ = "0.2.0"
