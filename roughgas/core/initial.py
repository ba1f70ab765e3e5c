"""The initial state of a run, identical for every engine: lattice placement and Maxwellian
velocities from the scene's seed (numpy PCG64).  The elastic, smooth equilibration that melts the
lattice (Sec. IV: "equilibrated with r = 1 and beta = -1") is run by each engine itself; since
the engines agree event for event, they agree on the equilibrated state too."""
from __future__ import annotations

import math

import numpy as np

from .scene import Scene, lattice_sites_per_side

__all__ = ["lattice_positions", "maxwellian_velocities", "initial_positions_velocities"]

def lattice_positions(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """N of the n^D sites of a square (2D) or simple-cubic (3D) lattice, chosen at random,
    n = ceil(N^(1/D)).  Refuses a density the lattice cannot hold without overlap."""
    D, N, L = scene.dimension, scene.particles, scene.box_length
    n = lattice_sites_per_side(D, N)
    spacing = L / n
    # the scene refused any density past this on loading (Scene validation)
    assert spacing > 1.0, spacing  # no overlap
    sites = np.sort(rng.choice(n ** D, size=N, replace=False))
    idx = np.stack(np.unravel_index(sites, (n,) * D), axis=1).astype(float)
    return (idx + 0.5) * spacing


def maxwellian_velocities(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """Gaussian velocities with zero total momentum, scaled to T_tr = 1 (T_tr = sum v^2 / (N D))."""
    v = rng.standard_normal((scene.particles, scene.dimension))
    v -= v.mean(axis=0)
    v *= math.sqrt(scene.particles * scene.dimension / float(np.sum(v * v)))
    return v


def initial_positions_velocities(scene: Scene):
    rng = np.random.Generator(np.random.PCG64(scene.seed))
    pos = lattice_positions(scene, rng)
    vel = maxwellian_velocities(scene, rng)
    return pos, vel


class InvalidStateError(ValueError):
    """A state no engine may start from (non-finite values, overlaps); names the particle."""


def check_state(L: float, pos, vel, spin=None, overlap_tolerance: float = 1e-10):
    """Refuse, before the first event, a state with non-finite positions, velocities or spins,
    positions outside [0, L), or two particles closer than 1 - overlap_tolerance diameters."""
    pos = np.asarray(pos, float)
    vel = np.asarray(vel, float)
    for name, a in (("position", pos), ("velocity", vel)) + ((("spin", np.asarray(spin, float)),)
                                                            if spin is not None else ()):
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise InvalidStateError(f"particle {i} has a non-finite {name}: {a[i].tolist()}")
    outside = (pos < 0) | (pos >= L)
    if outside.any():
        i = int(np.argwhere(outside)[0][0])
        raise InvalidStateError(f"particle {i} lies outside the box [0, {L:.6g}): {pos[i].tolist()}")
    from scipy.spatial import cKDTree
    tree = cKDTree(pos, boxsize=L)
    pairs = tree.query_pairs(1.0 - overlap_tolerance, output_type="ndarray")
    if len(pairs):
        i, j = (int(k) for k in pairs[0])
        d = pos[i] - pos[j]
        d -= L * np.floor(d / L + 0.5)
        raise InvalidStateError(f"particles {i} and {j} overlap: distance {np.linalg.norm(d):.17g} "
                                f"< 1 diameter ({len(pairs)} overlapping pairs)")
