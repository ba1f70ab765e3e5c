"""The reference engine: a slow, readable pure-Python event-driven simulation (the executable
specification).  ``collide`` is Eqs. (1)-(4); ``run`` runs a scene."""
from .engine import ReferenceEngine, State, collide, run

__all__ = ["ReferenceEngine", "State", "collide", "run"]
