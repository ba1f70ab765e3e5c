"""Checks: measurements the report makes directly, not from the cooling runs.

One abstraction: each function runs one independent check and returns its table (the two
engines event for event, energy conservation per engine, the three theory solvers against each
other, the Monte Carlo over the collision rule against A, B, C, the cost of the theory's accuracy,
the hard-case catalogue).  Every number a sentence of the report quotes about these checks is a
cell of one of these tables.
"""
from __future__ import annotations

import time
import warnings

import numpy as np
import pandas as pd

from ... import theory
from ...core.scene import scene_from_dict
from ...runner import run
from ..crosscheck import compare_engines
from ..hard_cases import run_catalogue
from ..montecarlo import hcs_constants_mc

__all__ = ["crosscheck_table", "solver_table", "mc_constants_table", "work_precision_theory",
           "hard_case_table", "WP_THEORY_CASES", "MC_CASES"]


def crosscheck_table(collisions: int) -> pd.DataFrame:
    rows = []
    for d in (dict(dimension=2, particles=200, volume_fraction=0.25, restitution=0.9, tangential_restitution=0.3),
              dict(dimension=3, particles=300, volume_fraction=0.2, restitution=0.8, tangential_restitution=-0.5,
                   contact_time=1e-3),
              dict(dimension=2, particles=3, volume_fraction=0.2, restitution=1.0, tangential_restitution=1.0)):
        d["stop"] = {"temperature": 1e-12, "time": 1e12}
        t0 = time.perf_counter()
        r = compare_engines(scene_from_dict(d), collisions)
        rows.append(dict(check="fast vs reference, event for event",
                         scene=f"{d['dimension']}D N={d['particles']} rho={d['volume_fraction']} r={d['restitution']} "
                               f"beta={d['tangential_restitution']} tc={d.get('contact_time', 0)}",
                         collisions=r.collisions_compared,
                         first_mismatch="none" if r.first_mismatch is None else r.first_mismatch,
                         max_time_rel_diff=r.max_time_rel, energies_identical=r.identical_energies_csv,
                         seconds=time.perf_counter() - t0))
    # conservation per engine
    for engine in ("reference", "fast"):
        for beta in (-1.0, 1.0):
            sc = scene_from_dict(dict(dimension=3, particles=200, volume_fraction=0.15, restitution=1.0,
                                      tangential_restitution=beta, stop={"collisions_per_particle": 100.0}))
            tr = run(sc, engine=engine)
            E = 1.5 * tr.samples["T"] + 1.5 * tr.samples["R"]
            rows.append(dict(check=f"energy conservation ({engine})", scene=f"3D N=200 r=1 beta={beta}",
                             collisions=tr.metadata["counters"]["collisions"], first_mismatch="",
                             max_time_rel_diff=float(np.max(np.abs(E / 1.5 - 1))), energies_identical="",
                             seconds=tr.metadata["wall_seconds"]))
    return pd.DataFrame(rows).rename(columns={"max_time_rel_diff": "max rel. difference (time or energy)"})


def solver_table() -> pd.DataFrame:
    rng = np.random.default_rng(7)
    taus = np.logspace(-2, 6, 30)
    worst = {"heyoka": 0.0, "scipy": 0.0}
    n = 0
    for dim in (2, 3):
        for r, b in zip(rng.uniform(0, 1, 10), rng.uniform(-1, 1, 10)):
            ex = theory.solve(dim, r, b, taus, solver="exact")
            for s in worst:
                o = theory.solve(dim, r, b, taus, solver=s, rtol=1e-13)
                for col in ("T", "R"):
                    e = ex[col].to_numpy()
                    m = e != 0
                    worst[s] = max(worst[s], float(np.max(np.abs(o[col].to_numpy()[m] / e[m] - 1))))
            n += 1
    return pd.DataFrame([dict(check=f"theory: {s} against exact (rtol 1e-13)", cases=n, tau_max=1e6,
                              max_rel_error=v) for s, v in worst.items()])


#: (dimension, r, beta) of the Monte Carlo check: smooth-ish, rough, and in between, both D
MC_CASES = ((2, 0.99, 0.0), (2, 0.6, 0.9), (3, 0.99, -0.5), (3, 0.3, 0.5))


def mc_constants_table(samples: int, seed: int = 2024) -> pd.DataFrame:
    """A, B, C from a Monte Carlo over the collision rule (reference.collide) against Eqs. (14)/(20),
    with the Monte Carlo's standard error."""
    rows = []
    for dim, r, beta in MC_CASES:
        q = theory.default_inertia(dim)
        t0 = time.perf_counter()
        mc = hcs_constants_mc(dim, r, beta, q, samples=samples, seed=seed)
        sec = time.perf_counter() - t0
        c = theory.constants(dim, r, beta, q)
        for name in ("A", "B", "C"):
            est, se = mc[name]
            exact = getattr(c, name)
            rows.append(dict(dimension=dim, r=r, beta=beta, constant=name, monte_carlo=float(est),
                             standard_error=float(se), exact=exact,
                             dev_over_SE=float((est - exact) / se) if se > 0 else np.nan,
                             samples=samples, seconds=sec))
    return pd.DataFrame(rows)


WP_THEORY_CASES = ((2, 0.99, 0.0), (3, 0.6, -0.9))
WP_THEORY_TAUS = np.logspace(-2, 6, 30)


def work_precision_theory(tolerances, repeats) -> pd.DataFrame:
    """Largest relative error against the exact solution and the median wall time of
    `repeats` solves, per method and tolerance (summed over the two cases)."""
    taus = WP_THEORY_TAUS
    rows = []
    exact = {cs: theory.solve(*cs, taus, solver="exact") for cs in WP_THEORY_CASES}
    methods = [("scipy", m) for m in ("RK45", "DOP853", "LSODA", "Radau")] + [("heyoka", None)]
    for solver, method in methods:
        for tol in tolerances:
            if solver == "scipy" and tol < 1e-13:
                continue  # below 100 eps scipy refuses
            if solver == "scipy" and method == "Radau" and tol < 1e-11:
                continue  # minutes per solve
            err, times = 0.0, []
            for cs in WP_THEORY_CASES:
                ts = []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    with warnings.catch_warnings(), np.errstate(all="ignore"):
                        warnings.simplefilter("ignore")  # loose tolerances overflow trial steps
                        o = theory.solve(*cs, taus, solver=solver, rtol=tol, method=method or "DOP853")
                    ts.append(time.perf_counter() - t0)
                times.append(float(np.median(ts)))
                for col in ("T", "R"):
                    e = exact[cs][col].to_numpy()
                    err = max(err, float(np.max(np.abs(o[col].to_numpy() / e - 1))))
            rows.append(dict(method=method or "heyoka (Taylor)", tolerance=tol, max_rel_error=err,
                             seconds=float(np.sum(times))))
    return pd.DataFrame(rows)


def hard_case_table(scale: str) -> pd.DataFrame:
    return run_catalogue(full=(scale == "paper"),
                         names=None if scale != "smoke" else ["start_at_contact", "invalid_states"])
