"""The fast engine: the reference's physics with numba-compiled scheduling (cells, event tree,
delayed updates).  :class:`FastEngine` implements the engine interface of
:mod:`roughgas.core.engine`."""
from .engine import FastEngine, FastState

__all__ = ["FastEngine", "FastState"]
