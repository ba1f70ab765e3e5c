"""The reference engine: a slow, readable pure-Python event-driven simulation (the executable
specification).  ``collide`` is Eqs. (1)-(4) for arrays of pairs; :class:`ReferenceEngine`
implements the engine interface of :mod:`roughgas.core.engine`."""
from .engine import ReferenceEngine, State, collide

__all__ = ["ReferenceEngine", "State", "collide"]

