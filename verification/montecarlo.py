"""An independent route to the HCS constants A, B, C (Eqs. 14 and 20): Monte Carlo over the
collision rule.

Pairs are drawn from the generalized HCS, Eq. (10) (Maxwellian velocities at T_tr, spins at
T_rot), with a uniformly random contact normal, weighted by the collision flux |g.n| of
approaching pairs (Eq. 7), and put through :func:`reference.collide`.  The flux-weighted mean
energy changes give the constants through

    dT/dtau = T^(1/2) <dE_tr>/4 and dR/dtau = T^(1/2) <dE_rot> gamma/4

(gamma = 2 in 2D, 1 in 3D), which follow from nu_E = G T^(1/2)/2, tau = G t (2D) or
(2/3) G t (3D), T_tr = (2/D) E_tr and T_rot = 2/(2D-3) E_rot.  Using (T, R) = (1, 0) and (1, 1)
with common random numbers: A = -<dE_tr>(1,0)/4, B = <dE_tr>(1,1)/4 + A, and
gamma B = gamma <dE_rot>(1,0)/4, gamma (B - C) = gamma <dE_rot>(1,1)/4.
"""
from __future__ import annotations

import numpy as np

from roughgas.reference import collide

A_RADIUS = 0.5


def _flux_mean(w, x):
    """Ratio estimator sum(w x)/sum(w) and its standard error (delta method)."""
    m = np.sum(w * x) / np.sum(w)
    n = len(w)
    se = np.sqrt(np.sum((w * (x - m)) ** 2)) / np.sum(w) * np.sqrt(n / (n - 1))
    return m, se


def hcs_constants_mc(dim: int, r: float, beta: float, q: float, samples: int, seed: int = 0):
    """Monte Carlo estimates {A, B, C: (value, standard error)}."""
    rng = np.random.default_rng(seed)
    I = q * A_RADIUS ** 2
    v1 = rng.standard_normal((samples, dim))
    v2 = rng.standard_normal((samples, dim))
    sd = (samples,) if dim == 2 else (samples, 3)
    z1 = rng.standard_normal(sd) / np.sqrt(I)   # spins at T_rot = 1
    z2 = rng.standard_normal(sd) / np.sqrt(I)
    n = rng.standard_normal((samples, dim))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    gn = np.sum((v1 - v2) * n, axis=1)
    w = np.where(gn < 0, -gn, 0.0)               # flux of approaching pairs
    keep = w > 0
    v1, v2, z1, z2, n, w = v1[keep], v2[keep], z1[keep], z2[keep], n[keep], w[keep]
    out = {}
    for R in (0.0, 1.0):
        s1, s2 = np.sqrt(R) * z1, np.sqrt(R) * z2
        a1, a2, b1, b2 = collide(n, v1, v2, s1, s2, r, beta, q, A_RADIUS)
        dE_tr = 0.5 * (np.sum(a1 ** 2 + a2 ** 2, axis=1) - np.sum(v1 ** 2 + v2 ** 2, axis=1))
        sq = (lambda s: s ** 2) if dim == 2 else (lambda s: np.sum(s ** 2, axis=1))
        dE_rot = 0.5 * I * (sq(b1) + sq(b2) - sq(s1) - sq(s2))
        out[R] = (_flux_mean(w, dE_tr), _flux_mean(w, dE_rot))
    (tr0, se_tr0), (rot0, se_rot0) = out[0.0]
    (tr1, se_tr1), (rot1, se_rot1) = out[1.0]
    A = (-tr0 / 4, se_tr0 / 4)
    B_from_tr = (tr1 / 4 + A[0], np.hypot(se_tr1, se_tr0) / 4)
    B = (rot0 / 4, se_rot0 / 4)
    C = (B[0] - rot1 / 4, np.hypot(se_rot0, se_rot1) / 4)
    return {"A": A, "B": B, "B_from_tr": B_from_tr, "C": C}
