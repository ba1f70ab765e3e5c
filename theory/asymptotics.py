"""The asymptotic and intermediate-time formulas of Sec. III and IV B.

Eq. (19): once T/R = K, T = T(tau0) / [1 + T(tau0)^(1/2) (F/2)(tau - tau0)]^2, so that
T ~ (F tau / 2)^(-2) and R ~ (F sqrt(K) tau / 2)^(-2) for tau -> infinity; the Fig. 1 curves
F(beta) and F sqrt(K)(beta) and their maxima; the intermediate regime of Eq. (25),
R(tau)/R(tau0) = (tau/tau0)^(-alpha) with alpha = 2C/A.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .constants import constants

__all__ = ["decay_eq19", "late_T", "late_R", "fig1_curves", "beta_max", "intermediate_R"]


def decay_eq19(F, T_at_tau0, tau0, tau):
    """Eq. (19): T(tau) after the ratio T/R has settled at K (for tau >= tau0)."""
    tau = np.asarray(tau, float)
    return T_at_tau0 / (1.0 + np.sqrt(T_at_tau0) * (F / 2.0) * (tau - tau0)) ** 2


def late_T(c, tau):
    """T ~ (F tau / 2)^(-2), the tau -> infinity limit of Eq. (19)."""
    return (c.F * np.asarray(tau, float) / 2.0) ** -2


def late_R(c, tau):
    """R ~ (F sqrt(K) tau / 2)^(-2)."""
    return (c.F_sqrtK * np.asarray(tau, float) / 2.0) ** -2


def fig1_curves(dim: int, r: float, betas, q=None) -> pd.DataFrame:
    """F and F sqrt(K) against beta (Fig. 1).  At beta = -1 the limit beta -> -1+ is reported
    (F sqrt(K) -> 0 since R stays constant; F -> 2 gamma C -> 0 for r < 1), flagged in the
    column ``limit``."""
    rows = []
    for b in np.asarray(betas, float):
        c = constants(dim, r, float(b), q)
        if c.B == 0.0:
            rows.append((b, 0.0 if r < 1 else np.nan, 0.0, True))
        else:
            rows.append((b, c.F, c.F_sqrtK, False))
    return pd.DataFrame(rows, columns=["beta", "F", "F_sqrtK", "limit"])


def beta_max(dim: int, r: float, which: str = "tr", q=None) -> float:
    """beta at which F ("tr", fastest decay of T) or F sqrt(K) ("rot") is largest (Fig. 1)."""
    from scipy.optimize import minimize_scalar

    if which not in ("tr", "rot"):
        raise ValueError(f"which must be 'tr' or 'rot', got {which!r}")
    f = (lambda b: -constants(dim, r, b, q).F) if which == "tr" else \
        (lambda b: -constants(dim, r, b, q).F_sqrtK)
    grid = np.linspace(-0.999, 0.999, 401)
    k = int(np.argmin([f(b) for b in grid]))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    return float(res.x)


def intermediate_R(c, R_at_tau0, tau0, tau):
    """Eq. (25): R(tau) = R(tau0) (tau/tau0)^(-alpha) in the intermediate regime (beta ~ -1)."""
    return R_at_tau0 * (np.asarray(tau, float) / tau0) ** (-c.alpha)
