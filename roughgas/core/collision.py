"""The collision model: which collision law a scene selects, and its coefficients.

One abstraction: :class:`CollisionLaw` names the functions of :mod:`.physics` that carry out one
collision (rough and smooth, 2D and 3D) and computes their coefficients from the scene.  Every
engine asks :func:`collision_law` for the law of its scene and calls those very functions (the
reference as Python, the fast engine compiled), so a new law is one function in
:mod:`.physics`, one entry in :data:`LAWS`, a scene field and its theory: no engine plumbing.

Coefficient rows: row 0 is the scene's law; row 1 the elastic smooth law (r = 1, beta = -1) of
the equilibration and of the t_c model (Sec. IV), which the engines apply when one of the two
particles collided less than t_c ago.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import physics
from .units import RADIUS

__all__ = ["CollisionLaw", "LAWS", "collision_law", "coefficient_rows"]


@dataclass(frozen=True)
class CollisionLaw:
    """One collision law: function names in :mod:`.physics` and its coefficient function."""
    name: str
    rough_2d: str
    rough_3d: str
    smooth_2d: str
    smooth_3d: str
    #: (r, beta, q) -> coefficient tuple passed to the functions (c_n, eta, c_w)
    coefficients: Callable

    def function(self, dimension: int, rotation: bool):
        """The physics function for one dimension, with or without rotation."""
        name = (self.rough_2d, self.rough_3d) if rotation else (self.smooth_2d, self.smooth_3d)
        return getattr(physics, name[dimension - 2])


#: The paper's law, Eqs. (1)-(4): constant normal and tangential restitution r and beta.
CONSTANT_RESTITUTION = CollisionLaw(
    name="constant_restitution", rough_2d="collide_2d", rough_3d="collide_3d",
    smooth_2d="collide_smooth_2d", smooth_3d="collide_smooth_3d",
    coefficients=lambda r, beta, q: physics.collision_coefficients(r, beta, q, RADIUS))

LAWS = {law.name: law for law in (CONSTANT_RESTITUTION,)}


def collision_law(scene) -> CollisionLaw:
    """The law a scene asks for (today every scene uses the paper's)."""
    return CONSTANT_RESTITUTION


def coefficient_rows(scene) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(the scene's coefficients, the elastic smooth ones of the equilibration and t_c model)."""
    law = collision_law(scene)
    return (law.coefficients(scene.restitution, scene.tangential_restitution, scene.q),
            law.coefficients(1.0, -1.0, scene.q))
