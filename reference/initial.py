"""The initial state of a run, identical for every engine: lattice placement and Maxwellian
velocities from the scene's seed (numpy PCG64).  The elastic, smooth equilibration that melts the
lattice (Sec. IV: "equilibrated with r = 1 and beta = -1") is run by each engine itself; since
the engines agree event for event, they agree on the equilibrated state too."""
from __future__ import annotations

import math

import numpy as np

from roughgas.scene import Scene, lattice_sites_per_side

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
