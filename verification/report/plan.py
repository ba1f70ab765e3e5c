"""Planning: what the report runs at each scale, and what that will cost.

One abstraction: a :class:`Plan` is the list of simulation runs of one scale (the scenes, the
folders under ``DIR/runs`` they write to, grouped into ensembles of seeds), built without running
anything.  The cost model turns a planned scene into a predicted number of collisions and
seconds from the theory's collision clock in closed form, so planning even the paper scale
takes well under a second.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import theory
from ...fast.engine import cell_occupancy
from ...theory.solve import exact_state_at_s

__all__ = ["SCALES", "SYSTEMS", "FIG9_R", "BETAS_2D", "BETAS_3D", "Ensemble", "Plan", "make_plan",
           "ensemble_tasks", "fig9_contact_time", "contact_g_plan", "wp_simulation_plan",
           "wp_tc_plan", "WP_TC_CONTACT_TIMES", "collision_clock", "planned_collisions",
           "planned_seconds", "planned_total", "estimate_seconds", "estimate", "GAUSS_R",
           "observables_for", "wp_ratio_plan", "WP_RATIO", "distribution_tasks", "snapshot_tasks", "SPATIAL",
           "LADDER_LARGE"]

# ---- scales -------------------------------------------------------------------------------------
A_TAU_MAX = 1e3        # the paper's range for r = 0.99
A_TAU_MAX_FIG8 = 1e5
BETAS_2D = (-1.0, -0.5, 0.0, 0.5, 1.0)
BETAS_3D = (-0.9, -0.5, 0.0, 0.5, 0.9)
SYSTEMS = ("2d_small", "2d_dilute", "2d_large", "3d_medium", "3d_dilute", "3d_large", "3d_dense")
FIG9_R = (0.2, 0.6, 0.8, 0.95, 0.99)
SCALES = {
    # system: (dimension, N, volume fraction, seeds, betas)
    "quick": {
        "2d_small": (2, 198, 0.25, 12, BETAS_2D), "2d_dilute": (2, 198, 0.01, 12, BETAS_2D),
        "2d_large": (2, 10_000, 0.25, 2, (-0.5, 1.0)),
        "3d_medium": (3, 1331, 0.087, 6, BETAS_3D), "3d_dilute": (3, 4096, 0.0021, 2, (-0.9, 0.9)),
        "3d_dense": (3, 8000, 0.23, 2, (-0.9, 0.9)),
        "fig9_seeds": 4, "wp_sizes": (50, 200, 800, 3200), "tc_N": 800,
        "crosscheck_collisions": 20_000, "wp_tolerances": (1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13, 1e-15),
        "wp_repeats": 3, "a_tau_max": A_TAU_MAX, "a_tau_fig8": A_TAU_MAX_FIG8,
        "mc_samples": 400_000,
        # the section "What the Gaussian theory leaves out": systems, DSMC seeds (same N as ED)
        "gauss_systems": ("2d_dilute", "2d_small", "3d_medium"), "gauss_betas": (-0.5, 0.0, 0.5, 1.0),
        "gauss_dsmc_seeds": 48, "wp_ratio_sizes": (50, 200, 800), "wp_ratio_seeds": (2, 8),
    },
    # a whole report in well under a minute, for the test suite (not a result to read)
    "smoke": {
        "2d_small": (2, 60, 0.25, 2, (-1.0, 0.0)), "2d_dilute": (2, 60, 0.01, 2, (0.0,)),
        "2d_large": (2, 200, 0.25, 1, (1.0,)),
        "3d_medium": (3, 60, 0.087, 2, (-0.9, 0.0, 0.9)),
        "fig9_seeds": 1, "wp_sizes": (30, 60), "tc_N": 100,
        "crosscheck_collisions": 500, "wp_tolerances": (1e-4, 1e-10), "wp_repeats": 1, "g_scale": 0.1,
        "a_tau_max": 10.0, "a_tau_fig8": 30.0, "mc_samples": 20_000,
        "gauss_systems": ("2d_dilute", "3d_medium"), "gauss_betas": (0.0,), "gauss_dsmc_seeds": 4,
        "wp_ratio_sizes": (30, 60), "wp_ratio_seeds": (2,),
    },
    "paper": {
        "2d_small": (2, 198, 0.25, 32, BETAS_2D), "2d_dilute": (2, 198, 0.01, 32, BETAS_2D),
        "2d_large": (2, 99_856, 0.25, 2, (-0.5, 1.0)),
        "3d_medium": (3, 1331, 0.087, 16, BETAS_3D), "3d_dilute": (3, 4096, 0.0021, 4, (-0.9, 0.9)),
        "3d_large": (3, 68_921, 0.0023, 1, (-0.9, 0.9)), "3d_dense": (3, 54_872, 0.23, 1, (-0.9, 0.9)),
        "fig9_seeds": 16, "wp_sizes": (50, 200, 800, 3200, 12800), "tc_N": 4000,
        "crosscheck_collisions": 50_000, "wp_tolerances": (1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13, 1e-15),
        "wp_repeats": 3, "a_tau_max": A_TAU_MAX, "a_tau_fig8": A_TAU_MAX_FIG8,
        "mc_samples": 1_000_000,
        "gauss_systems": ("2d_dilute", "2d_small", "3d_dilute", "3d_medium"), "gauss_betas": (-0.5, 0.0, 0.5, 1.0),
        "gauss_dsmc_seeds": 128, "wp_ratio_sizes": (50, 200, 800, 3200), "wp_ratio_seeds": (2, 8, 32),
    },
}


def fig9_contact_time(r: float) -> float:
    """As the paper: t_c = 1e-6 only for r <= 0.6."""
    return 1e-6 if r <= 0.6 else 0.0


# ---- the runs -------------------------------------------------------------------------------------
def _t_max(dim, rho, r, beta, a_tau):
    c = theory.constants(dim, r, beta)
    return theory.t_from_tau(dim, rho, a_tau / c.A)


def observables_for(dim: int) -> list[str]:
    """The cumulants of the Gaussian section: a20, a02, a11, and vw_alignment in 3D."""
    return ["a20", "a02", "a11"] + (["vw_alignment"] if dim == 3 else [])


#: the observables of the spatial instability (section "The ladder"): event-driven runs only
SPATIAL = ("flow_energy", "density_contrast")
#: the large system of Fig. 4a: its event-driven runs carry SPATIAL and seed 1 draws snapshots
LADDER_LARGE = "2d_large"


def ensemble_tasks(root: Path, name, dim, N, rho, seeds, r, beta, a_tau, tc=0.0, sampling=10,
                   engine="fast", observables=()):
    """The run tasks (scene dict, folder, engine, checkpoint_every) of seeds 1..seeds, and
    their common folder (under runs/dsmc/ for the DSMC engine)."""
    d = dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
             tangential_restitution=beta, contact_time=tc,
             stop={"temperature": 1e-14, "collisions_per_particle": 1e7,
                   "time": _t_max(dim, rho, r, beta, a_tau)},
             sampling={"first": 0.01, "per_decade": sampling})
    if observables:
        d["observables"] = list(observables)
    base = Path(root) / "runs" / ("dsmc" if engine == "dsmc" else "")
    folder = base / f"{name}" / f"r={r},beta={beta},tc={tc}"
    return [({**d, "seed": s}, str(folder / f"seed-{s}"), engine, None) for s in range(1, seeds + 1)], folder


@dataclass
class Ensemble:
    """Seeds 1..n of one scene."""
    system: str
    dim: int
    N: int
    rho: float
    r: float
    beta: float
    tc: float
    folder: Path
    tasks: list = field(repr=False)
    engine: str = "fast"

    @property
    def seeds(self) -> int:
        return len(self.tasks)


@dataclass
class Plan:
    """The cooling ensembles of one scale (Figs. 2-9), keyed by (system, r, beta, t_c); the
    Fig. 9 ensembles have the system name 'fig9'."""
    scale: str
    S: dict
    out: Path
    ensembles: dict
    #: the section "What the Gaussian theory leaves out": (system, r, beta, engine) -> Ensemble;
    #: its r = 0.99 event-driven ensembles are those of Figs. 2-7 where they exist (same folders)
    gaussian: dict = field(default_factory=dict)

    @property
    def tasks(self) -> list:
        seen, out = set(), []
        for e in (*self.ensembles.values(), *self.gaussian.values()):
            for t in e.tasks:
                if t[1] not in seen:
                    seen.add(t[1])
                    out.append(t)
        return out

    def systems(self) -> list[str]:
        return [n for n in SYSTEMS if n in self.S]


def make_plan(scale: str, out: str | Path) -> Plan:
    """Every cooling ensemble of a scale; nothing is run or written."""
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {', '.join(SCALES)}, got {scale!r}")
    S, out = SCALES[scale], Path(out)
    ens, gauss = {}, {}
    for name in SYSTEMS:
        if name not in S:
            continue
        dim, N, rho, seeds, betas = S[name]
        obs = observables_for(dim) if name in S["gauss_systems"] else ()
        ed_obs = (*obs, *SPATIAL) if obs or name == LADDER_LARGE else ()
        for beta in betas:
            tasks, folder = ensemble_tasks(out, name, dim, N, rho, seeds, 0.99, beta, S["a_tau_max"],
                                           observables=ed_obs)
            ens[(name, 0.99, beta, 0.0)] = Ensemble(name, dim, N, rho, 0.99, beta, 0.0, folder, tasks)
        if not obs:
            continue
        for r in GAUSS_R:
            for beta in S["gauss_betas"]:
                for engine, n in (("fast", seeds), ("dsmc", S["gauss_dsmc_seeds"])):
                    if engine == "fast" and (name, r, beta, 0.0) in ens:
                        gauss[(name, r, beta, engine)] = ens[(name, r, beta, 0.0)]
                        continue
                    tasks, folder = ensemble_tasks(out, name, dim, N, rho, n, r, beta, S["a_tau_max"],
                                                   engine=engine,
                                                   observables=ed_obs if engine == "fast" else obs)
                    gauss[(name, r, beta, engine)] = Ensemble(name, dim, N, rho, r, beta, 0.0, folder,
                                                              tasks, engine)
    dim, N, rho, _, _ = S["3d_medium"]
    for r in FIG9_R:
        tc = fig9_contact_time(r)
        tasks, folder = ensemble_tasks(out, "3d_medium_fig9", dim, N, rho, S["fig9_seeds"], r, -0.9,
                                       S["a_tau_fig8"], tc=tc)
        ens[("fig9", r, -0.9, tc)] = Ensemble("3d_medium_fig9", dim, N, rho, r, -0.9, tc, folder, tasks)
    return Plan(scale, S, out, ens, gauss)


#: the restitutions of the Gaussian section (its betas are the scale's "gauss_betas")
GAUSS_R = (0.9, 0.99)


def distribution_tasks(plan: Plan) -> list:
    """Seed 1 of every ensemble of the Gaussian section: these runs also write distributions.csv
    (the same run otherwise, so the ensembles reuse it)."""
    return [e.tasks[0] for e in plan.gaussian.values()]


def snapshot_tasks(plan: Plan) -> list:
    """Seed 1 of each ensemble of the large 2D system (Fig. 4a): these runs also draw snapshots
    of the particles (the same run otherwise, so the ensembles reuse it)."""
    return [e.tasks[0] for k, e in plan.ensembles.items() if k[0] == LADDER_LARGE]


CONTACT_G_SYSTEMS = ((2, 0.01, 400), (2, 0.1, 1000), (2, 0.25, 2000), (3, 0.0021, 1000),
                     (3, 0.087, 2000), (3, 0.23, 4000))


def contact_g_plan(out: Path, scale: str, size: float = 1.0):
    """Elastic smooth runs for g(2a): tasks, and (dim, rho, N, folder) per task."""
    tasks, meta = [], []
    for dim, rho, N in CONTACT_G_SYSTEMS:
        seeds = 4 if scale == "paper" else 2
        N = max(50, int(N * size))
        for s in range(1, seeds + 1):
            d = dict(dimension=dim, particles=N, volume_fraction=rho, restitution=1.0, tangential_restitution=-1.0,
                     seed=s, stop={"collisions_per_particle": 200.0 * size, "temperature": 1e-9})
            folder = Path(out) / "runs" / "contact_g" / f"{dim}d_rho={rho}" / f"seed-{s}"
            tasks.append((d, str(folder), "fast", None))
            meta.append((dim, rho, N, folder))
    return tasks, meta


#: the work-precision simulation: smooth disks, rho = 0.05, r = 0.98, to A tau = 10
WP_SIM = dict(dim=2, rho=0.05, r=0.98, beta=-1.0, a_tau=10.0)


def wp_simulation_plan(out: Path, S: dict):
    """[(N, seeds, tasks, folder)] for N in the scale's sizes and 1 and 4 seeds."""
    p = WP_SIM
    return [(N, seeds, *ensemble_tasks(out, f"wp_sim/N={N}", p["dim"], N, p["rho"], seeds, p["r"],
                                       p["beta"], p["a_tau"], sampling=5))
            for N in S["wp_sizes"] for seeds in (1, 4)]


#: the work-precision of the late-time T/R: rough disks in the most dilute system, both engines
WP_RATIO = dict(dim=2, rho=0.01, r=0.9, beta=0.0, a_tau=100.0)


def wp_ratio_plan(out: Path, S: dict):
    """[(engine, N, seeds, tasks, folder)] for N in the scale's sizes, seeds in its seed counts."""
    p = WP_RATIO
    return [(engine, N, seeds, *ensemble_tasks(out, f"wp_ratio/N={N},seeds={seeds}", p["dim"], N, p["rho"],
                                               seeds, p["r"], p["beta"], p["a_tau"], sampling=5, engine=engine))
            for engine in ("fast", "dsmc") for N in S["wp_ratio_sizes"] for seeds in S["wp_ratio_seeds"]]


WP_TC = dict(dim=2, rho=0.4, r=0.3, beta=-1.0, a_tau=30.0, seeds=2)
WP_TC_CONTACT_TIMES = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)


def wp_tc_plan(out: Path, S: dict):
    """[(t_c, tasks, folder)]: the t_c model at the scale's N."""
    p, N = WP_TC, S["tc_N"]
    return [(tc, *ensemble_tasks(out, f"wp_tc/N={N}", p["dim"], N, p["rho"], p["seeds"], p["r"],
                                 p["beta"], p["a_tau"], tc=tc, sampling=5))
            for tc in WP_TC_CONTACT_TIMES]


# ---- the cost model -------------------------------------------------------------------------------
#: seconds per collision and per cell crossing of the fast engine on this 2-core machine, and
#: per run (process start, kernel load, equilibration): measured with roughgas bench and the
#: counters of the report's own runs; used only to say beforehand how long a report takes
COST_COLLISION = {2: 3.3e-6, 3: 4.8e-6}
COST_CROSSING = 0.6e-6
COST_RUN = 0.4
_CLOCK_INTERVALS = 2048


def _tau_of_s(c, s_hi: float, n: int = _CLOCK_INTERVALS):
    """tau at the n + 1 edges of [0, s_hi]: int T(s)^(-1/2) ds by 20-point Gauss-Legendre on
    each of n equal intervals (T from the closed form exp(M s) (1, 0)), all at once."""
    x, w = np.polynomial.legendre.leggauss(20)
    edges = np.linspace(0.0, s_hi, n + 1)
    h = s_hi / n
    nodes = edges[:-1, None] + 0.5 * h * (x[None, :] + 1.0)
    T, _ = exact_state_at_s(c, 1.0, 0.0, nodes)
    with np.errstate(over="ignore", divide="ignore"):
        pieces = 0.5 * h * (T ** -0.5 @ w)
    return edges, np.concatenate(([0.0], np.cumsum(pieces)))


@functools.lru_cache(maxsize=None)
def collision_clock(dim: int, r: float, beta: float, tau_end: float) -> float:
    """s(tau_end) = int_0^tau_end T^(1/2) dtau from T(0) = 1, R(0) = 0.

    tau(s) is explicit (a quadrature of the closed form), so s is found by doubling an
    interval [0, s_hi] until it holds tau_end and interpolating on 2048 sub-intervals;
    T <= 1 gives s <= tau.  Cached: the seeds of an ensemble share their scene.  (The former
    route, theory.solve at 400 points, inverted tau(s) by Newton at each point: 0.4-0.6 s per
    planned run, ten minutes at paper scale.)"""
    if tau_end <= 0.0:
        return 0.0
    c = theory.constants(dim, r, beta)
    s_hi = min(tau_end, 1.0)
    while True:
        edges, tau = _tau_of_s(c, s_hi)
        if tau[-1] >= tau_end or s_hi >= tau_end:
            break
        s_hi = min(2.0 * s_hi, tau_end)
    if tau[-1] < tau_end:   # only where T = 1 throughout (s = tau) up to round-off
        return float(s_hi)
    return float(np.interp(tau_end, tau, edges))


def planned_collisions(d: dict) -> float:
    """Collisions a planned run will make: N c/2, with c = s/2 (2D) or 3s/4 (3D) collisions per
    particle and s = int T^(1/2) dtau the collision clock of the theory up to the run's end."""
    dim = d["dimension"]
    tau_end = float(theory.tau_from_t(dim, d["volume_fraction"], d["stop"]["time"]))
    s_end = collision_clock(dim, float(d["restitution"]), float(d["tangential_restitution"]), tau_end)
    c = s_end / 2 if dim == 2 else 0.75 * s_end
    return d["particles"] * (c + d.get("equilibration", 20)) / 2


#: DSMC: seconds per collision (about 5e6 collisions per second) and per run in a pool's worker
COST_DSMC_COLLISION = 2e-7
COST_DSMC_RUN = 0.03


def planned_seconds(d: dict, engine: str = "fast") -> float:
    """Collisions plus cell crossings: a particle crosses D sqrt(2T/pi)/w cell faces per unit time
    against G T^(1/2)/2 collisions, so each pair collision brings 2 D sqrt(2/pi)/(w G) crossings.
    DSMC: collisions only."""
    if engine == "dsmc":
        return planned_collisions(d) * COST_DSMC_COLLISION + COST_DSMC_RUN
    dim = d["dimension"]
    n = theory.number_density(dim, d["volume_fraction"])
    w = max(1.0, (cell_occupancy(dim, d["volume_fraction"]) / n) ** (1.0 / dim))
    G = theory.time_scale(dim, d["volume_fraction"])
    coll = planned_collisions(d)
    cross = coll * 2 * dim * math.sqrt(2 / math.pi) / (w * G)
    return coll * COST_COLLISION[dim] + cross * COST_CROSSING + COST_RUN


def planned_total(tasks) -> float:
    return sum(planned_collisions(d) for d, *_ in tasks)


def estimate_seconds(tasks, jobs=None) -> float:
    return sum(planned_seconds(t[0], t[2] if len(t) > 2 else "fast") for t in tasks) / (jobs or os.cpu_count() or 1)


def estimate(tasks, jobs=None) -> tuple[float, float]:
    """(collisions, wall seconds on `jobs` processes) of the planned tasks, computed once."""
    return planned_total(tasks), estimate_seconds(tasks, jobs)
