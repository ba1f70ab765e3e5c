"""DSMC against the event-driven engine in the most dilute systems of the paper (2D volume
fraction 0.01, 3D 0.0021): there the gas is a Boltzmann gas to within the density and molecular
chaos holds until correlations build up, so ensembles of both engines must agree in T and R
within their combined standard errors (computed here over seeds) at every sample time.

The scenes are those of scenes/2d_dilute.toml and scenes/3d_dilute.toml (no t_c: at these
densities the event-driven engine needs none; DSMC refuses contact_time > 0), rough (r = 0.9,
beta = 0, where T and R are coupled and the non-Gaussian part is largest), with small N and a
short run to T = 0.3 in the default suite and a longer one behind the validation marker.
A disagreement of more than Z_MAX combined standard errors at any sample is a failure; each
test also checks that its resolution (the combined relative standard error of T at the end)
is fine enough for the agreement to mean something."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from roughgas import theory
from roughgas.core.scene import load_scene
from roughgas.runner import run

#: at ~30-60 sample times (correlated), |z| > 4 has a chance below 1e-3 for agreeing ensembles
Z_MAX = 4.0
SCENES = {2: "scenes/2d_dilute.toml", 3: "scenes/3d_dilute.toml"}


def _time_to(dim, rho, r, beta, T_end):
    """t at which the theory's T reaches T_end."""
    f = lambda lt: float(theory.solve(dim, r, beta, [10 ** lt], solver="exact")["T"].iloc[0]) - T_end
    return float(theory.t_from_tau(dim, rho, 10 ** brentq(f, -3, 8)))


def _ensemble(dim, N, seeds, engine, T_end, r=0.9, beta=0.0):
    from pathlib import Path
    base = load_scene(Path(__file__).resolve().parent.parent / SCENES[dim])
    rho = base.volume_fraction
    t_end = _time_to(dim, rho, r, beta, T_end)
    runs = []
    for s in range(1, seeds + 1):
        sc = base.replace(particles=N, restitution=r, tangential_restitution=beta, seed=s, contact_time=0.0,
                          stop=dict(temperature=1e-14, collisions_per_particle=1e7, time=t_end),
                          sampling=dict(first=0.01, per_decade=10))
        runs.append(run(sc, engine).samples)
    n = min(len(f) for f in runs)
    t = runs[0]["t"].to_numpy()[:n]
    assert all(np.array_equal(f["t"].to_numpy()[:n], t) for f in runs)
    out = {"t": t}
    for q in ("T", "R"):
        a = np.array([f[q].to_numpy()[:n] for f in runs])
        out[q] = (a.mean(axis=0), a.std(axis=0, ddof=1) / math.sqrt(seeds))
    return out


def _compare(dim, N, seeds_ed, seeds_dsmc, T_end, resolution):
    ed = _ensemble(dim, N, seeds_ed, "fast", T_end)
    ds = _ensemble(dim, N, seeds_dsmc, "dsmc", T_end)
    n = min(len(ed["t"]), len(ds["t"]))
    assert np.array_equal(ed["t"][:n], ds["t"][:n])
    assert n >= 10
    worst = {}
    for q in ("T", "R"):
        me, se, md, sd = ed[q][0][:n], ed[q][1][:n], ds[q][0][:n], ds[q][1][:n]
        comb = np.sqrt(se ** 2 + sd ** 2)
        ok = comb > 0                        # at t = 0: T = 1, R = 0 exactly in both
        z = (me[ok] - md[ok]) / comb[ok]
        worst[q] = float(np.max(np.abs(z)))
        assert worst[q] < Z_MAX, (q, worst[q], np.round(z, 2))
    rel = math.sqrt(ed["T"][1][n - 1] ** 2 + ds["T"][1][n - 1] ** 2) / ds["T"][0][n - 1]
    assert rel < resolution, rel                 # the agreement is at a resolution that means something
    assert ds["T"][0][n - 1] < 0.6               # the gas has cooled (to T of order T_end)
    return worst, rel


@pytest.mark.parametrize("dim,N", [(2, 1000), (3, 1000)])
def test_dsmc_and_event_driven_agree_in_the_most_dilute_systems(dim, N):
    _compare(dim, N, seeds_ed=32, seeds_dsmc=64, T_end=0.3, resolution=0.01)


@pytest.mark.validation
@pytest.mark.parametrize("dim,N", [(2, 4000), (3, 4096)])
def test_dsmc_and_event_driven_agree_in_the_most_dilute_systems_long(dim, N):
    """To T = 1e-3 (tens of collisions per particle, into the late-time ratio T/R = K).

    Status when written: the 2D case FAILS.  ED's T rises above DSMC's as the gas cools, from
    z ~ 2 near the middle of the run to z = 9.3 combined standard errors at the last samples
    (N = 4000, 64 ED / 128 DSMC seeds).  Not explained yet; a candidate is velocity
    correlations (shear modes) in a box of L ~ 560 diameters, larger than the instability
    length at r = 0.9.  The 3D case was not run to the end."""
    _compare(dim, N, seeds_ed=64, seeds_dsmc=128, T_end=1e-3, resolution=0.005)
