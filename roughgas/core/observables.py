"""Observables as a registry: a name maps to one function of a snapshot and the scene.

One abstraction: :data:`OBSERVABLES`.  The runner computes the temperatures and the observables a
scene asks for at the sample times, from the engine's :class:`~.engine.Snapshot`, for every
engine in one order, so the engines agree on them by construction; nothing is computed for an
observable nobody asked for.  Adding an observable is one function and one line here.

The sums are plain left-to-right loops (compiled, the same for every engine), so an energies.csv
does not depend on how an engine stores its arrays.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import physics
from .jit import jit
from .units import moment_of_inertia, rotational_degrees_of_freedom

__all__ = ["Observable", "OBSERVABLES", "temperatures", "sum_squares", "sum_fourth_of_norms"]

sum_squares = jit(physics.sum_squares)
sum_fourth_of_norms = jit(physics.sum_fourth_of_norms)


def temperatures(snap, scene) -> tuple[float, float]:
    """T = T_tr = sum v^2 / (N D) and R = T_rot = I sum w^2 / (N (2D - 3)); R = 0 without spins."""
    N, D = snap.velocities.shape
    T = sum_squares(snap.velocities) / (N * D)
    if snap.spins is None:
        return T, 0.0
    I = moment_of_inertia(scene.q)
    return T, I * sum_squares(snap.spins) / (N * rotational_degrees_of_freedom(D))


def kurtosis(snap, scene) -> float:
    """<v^4>/<v^2>^2 of the translational velocities (2 in 2D, 5/3 in 3D for a Maxwellian)."""
    v = snap.velocities
    v2 = sum_squares(v)
    return v.shape[0] * sum_fourth_of_norms(v) / (v2 * v2)


@dataclass(frozen=True)
class Observable:
    function: Callable
    description: str


#: name -> observable; the name is the column of energies.csv
OBSERVABLES = {
    "kurtosis": Observable(kurtosis, "translational velocity kurtosis <v^4>/<v^2>^2 "
                                     "(2 in 2D and 5/3 in 3D for a Maxwellian)"),
}
