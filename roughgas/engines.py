"""The engine registry: ``--engine NAME`` -> the class that implements
:class:`roughgas.core.engine.Engine`.  A new engine is one class and one line here."""
from __future__ import annotations

from .core.engine import Engine
from .dsmc.engine import DSMCEngine
from .fast import FastEngine
from .reference import ReferenceEngine

__all__ = ["ENGINES", "engine_class", "UnknownEngine"]

ENGINES: dict[str, type[Engine]] = {
    "dsmc": DSMCEngine,
    "fast": FastEngine,
    "reference": ReferenceEngine,
}


class UnknownEngine(ValueError):
    """An engine name the registry does not know."""


def engine_class(name: str) -> type[Engine]:
    try:
        return ENGINES[name]
    except (KeyError, TypeError):
        raise UnknownEngine(f"unknown engine {name!r}; choose one of {', '.join(ENGINES)}") from None
