"""The initial state of a run, identical for every engine: lattice placement and Maxwellian
velocities from the scene's seed (numpy PCG64).  The elastic, smooth equilibration that melts the
lattice (Sec. IV: "equilibrated with r = 1 and beta = -1") is run by each engine itself; since
the engines agree event for event, they agree on the equilibrated state too."""
from __future__ import annotations

import math

import numpy as np

from roughgas.scene import Scene, SceneError

__all__ = ["lattice_positions", "maxwellian_velocities", "initial_positions_velocities"]

#: smallest gap between lattice neighbours, in diameters
LATTICE_GAP = 1e-6


def lattice_positions(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """N of the n^D sites of a square (2D) or simple-cubic (3D) lattice, chosen at random,
    n = ceil(N^(1/D)).  Refuses a density the lattice cannot hold without overlap."""
    D, N, L = scene.dimension, scene.particles, scene.box_length
    n = math.ceil(round(N ** (1.0 / D), 9))
    while n ** D < N:
        n += 1
    spacing = L / n
    if spacing < 1.0 + LATTICE_GAP:
        rho_max = scene.volume_fraction * (spacing / (1.0 + LATTICE_GAP)) ** D
        raise SceneError(
            f"scene field 'volume_fraction' = {scene.volume_fraction!r}: the initial lattice of "
            f"{n}^{D} sites for N = {N} overlaps (spacing {spacing:.6f} < 1 diameter); "
            f"at this N it reaches at most {rho_max:.6f}")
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
