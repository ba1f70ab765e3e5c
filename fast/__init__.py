"""The fast engine: the reference's physics with numba-compiled scheduling (cells, event tree,
delayed updates).  ``run`` runs a scene; ``FastEngine`` owns the state of one run."""
from .engine import FastEngine, run

__all__ = ["FastEngine", "run"]
