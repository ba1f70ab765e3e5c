"""The hard-case catalogue: named cases that must stay numerically stable.

Every case has a small version (in the test suite) and a full version (in the report).  A case
is a list of named :class:`Check` s, each with what it measured, its tolerance, where that
tolerance comes from, and whether it passed; the case passes iff every check passes.  Its
headline check (the first) gives the ``measured`` and ``tolerance`` columns of
:func:`run_catalogue`, which adds the wall time; :func:`checks_table` lists every check.  Where a
case meets a real limit, it says so in its ``note`` and the engine refuses that input clearly
instead of producing wrong numbers.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import theory
from ..core import physics
from ..core.initial import InvalidStateError
from ..core.scene import SceneError, max_volume_fraction, scene_from_dict
from ..fast import FastEngine
from ..reference import ReferenceEngine
from ..runner import InelasticCollapse, Runner
from .crosscheck import compare_engines

__all__ = ["CASES", "run_catalogue", "checks_table", "Result", "Check"]

#: how a check compares its measured value with its tolerance
RELATIONS = {"<=": lambda m, t: m <= t, "==": lambda m, t: m == t, ">=": lambda m, t: m >= t}

#: tolerance sources used by several checks
EXACT = "exact: a count of wrong outcomes, any one is a failure"
EXACT_FLOAT = "exact: the same floating-point operations must give the same result bit for bit"
OVERLAP = ("geometry: positions carry round-off of order 1e-15 L; 1e-10 is the overlap bound "
           "used throughout the test suite, far above round-off, far below any physical overlap")


@dataclass
class Check:
    """One named check of a case: ``measured <relation> tolerance``."""
    name: str
    measured: float
    tolerance: float
    tolerance_source: str
    relation: str = "<="
    passed: bool = field(init=False)

    def __post_init__(self):
        m = float(self.measured)
        self.measured = m
        self.passed = bool(RELATIONS[self.relation](m, float(self.tolerance)))  # NaN fails

    def as_dict(self) -> dict:
        return dict(check=self.name, measured=self.measured, relation=self.relation,
                    tolerance=self.tolerance, tolerance_source=self.tolerance_source,
                    passed=self.passed)


@dataclass
class Result:
    """A case's checks (the first is the headline), what the headline measures, a note."""
    what: str
    checks: list
    note: str = ""
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)

    @property
    def measured(self) -> float:
        return self.checks[0].measured

    @property
    def tolerance(self) -> float:
        return self.checks[0].tolerance

    def failed(self) -> list:
        return [c.name for c in self.checks if not c.passed]


def _scene(**kw):
    base = dict(dimension=2, particles=2, volume_fraction=0.01, restitution=0.9,
                tangential_restitution=0.0, equilibration=0,
                stop={"temperature": 1e-300, "collisions_per_particle": 1e300, "time": 1e300})
    base.update(kw)
    return scene_from_dict(base)


def _fast(sc, pos, vel, spin=None, log=64):
    e = FastEngine(sc, log_capacity=log)
    e.start_from(pos, vel, spin)
    return e


def _energy(e):
    E = 0.5 * float(np.sum(e.state.v ** 2))
    if e.state.spin.size:
        E += 0.5 * e.I * float(np.sum(e.state.spin ** 2))
    return E


def _min_distance(e):
    x = e.state.x + e.state.v * (e.time - e.state.clock)
    d = x[:, :, None] - x[:, None, :]
    d -= e.L * np.floor(d / e.L + 0.5)
    r = np.sqrt(np.sum(d * d, axis=0))
    np.fill_diagonal(r, np.inf)
    return float(r.min())


# ---- 1. inelastic collapse -------------------------------------------------------------------
def inelastic_collapse(full: bool) -> Result:
    N = 2000 if full else 400
    sc = scene_from_dict(dict(dimension=2, particles=N, volume_fraction=0.5, restitution=0.2,
                              tangential_restitution=-1.0, stop={"temperature": 1e-6}))
    t0 = time.perf_counter()
    try:
        Runner(sc).run()
        detected, msg = False, ""
    except InelasticCollapse as e:
        detected, msg = True, str(e)
    detect_s = time.perf_counter() - t0
    # with t_c the run must reach one of its stop conditions (no collapse, no hang)
    tr = Runner(sc.replace(contact_time=1e-4)).run()
    stopped_by = tr.metadata["stopped_by"]
    reached = stopped_by in ("temperature", "collisions_per_particle", "time")
    # t_c at r near 1: the fraction of collisions it makes elastic is negligible
    soft = scene_from_dict(dict(dimension=2, particles=N, volume_fraction=0.25, restitution=0.99,
                                tangential_restitution=0.0, contact_time=1e-5,
                                stop={"temperature": 0.05}))
    m = Runner(soft).run().metadata["counters"]
    frac = m["elastic_by_contact_time"] / max(m["collisions"], 1)
    checks = [
        Check("fraction of collisions made elastic by t_c = 1e-5 at r = 0.99", frac, 1e-3,
              "physics: each collision made elastic changes the cooling rate by its share, so "
              "1e-3 bounds the t_c model's bias of the cooling rate at 1e-3 relative, below the "
              "statistical error of a run"),
        Check("collapse without t_c not detected (rho = 0.5, r = 0.2)", 0 if detected else 1, 0, EXACT),
        Check("collapse message does not say 'inelastic collapse' and name particles",
              0 if ("inelastic collapse" in msg and "particles" in msg) else 1, 0, EXACT),
        Check("run with t_c = 1e-4 not ended by a stop condition", 0 if reached else 1, 0, EXACT),
    ]
    return Result("fraction of collisions made elastic by t_c = 1e-5 at r = 0.99", checks,
                  note=f"rho = 0.5, r = 0.2 without t_c: collapse detected in {detect_s:.2f} s "
                       f"({msg[:60]}...); with t_c = 1e-4 the run reaches its stop condition "
                       f"({stopped_by}, T = {tr.samples['T'].iloc[-1]:.2g}): {reached}")


# ---- 2. grazing contacts -----------------------------------------------------------------------
def grazing(full: bool) -> Result:
    worst, overlap = 0.0, 0.0
    wrong, doubles = [], []
    offsets = (1e-12, 1e-13, 1e-14, 3e-15) if full else (1e-12,)
    for delta in offsets:
        for sign in (-1.0, 1.0):  # hit just inside, miss just outside
            b = 1.0 + sign * delta
            sc = _scene(dimension=2, particles=2, volume_fraction=0.01)
            L = sc.box_length
            pos = np.array([[L / 2 - 3.0, L / 2], [L / 2, L / 2 + b]])
            vel = np.array([[1.0, 0.0], [-1.0, 0.0]])
            e = _fast(sc, pos, vel)
            E0 = _energy(e)
            e.advance(2.0, 1)  # the pair meets at t ~ 1.5 if it hits
            hit = e.collisions == 1
            if hit != (sign < 0):
                wrong.append(f"b = 1{sign * delta:+g}: {'hit' if hit else 'missed'}")
                continue
            if hit:
                t = e.event_log()[0][2]
                x1 = pos[0] + vel[0] * t
                x2 = pos[1] + vel[1] * t
                n = (x1 - x2) / np.linalg.norm(x1 - x2)
                g = vel[0] - vel[1]
                gn = float(g @ n)
                gt = g - gn * n
                dE = physics.collision_energy_change(gn * gn, float(gt @ gt), sc.restitution,
                                                     sc.tangential_restitution, sc.q)
                worst = max(worst, abs(_energy(e) - E0 - dE) / E0)
                overlap = max(overlap, 1.0 - _min_distance(e))
                # no second collision at the same contact: the next one needs a box crossing
                e.advance(t + (L - 2.5) / 2.0, 2)
                if e.collisions > 1:
                    doubles.append(f"b = {b!r}")
    checks = [
        Check("energy accounting error of grazing collisions / E", worst, 1e-13,
              "round-off: ~450 ulp of E, the error of the O(10) operations of one collision "
              "with a wide margin; a wrong normal at grazing incidence gives errors of order 1e-6"),
        Check("wrong hit/miss decisions at impact parameters 1 -+ delta", len(wrong), 0, EXACT),
        Check("largest overlap after a grazing collision", overlap, 1e-10, OVERLAP),
        Check("second collisions at the same contact", len(doubles), 0, EXACT),
    ]
    problems = wrong + [f"double collision at {d}" for d in doubles]
    return Result("energy accounting error of grazing collisions / E (impact parameter 1 - 1e-12)",
                  checks, note="; ".join(problems) or
                  f"impact parameters 1 -+ {offsets}: hits and misses as exact")


# ---- 3. starting at contact --------------------------------------------------------------------
def at_contact(full: bool) -> Result:
    bad_approach, bad_separate, overlap = [], [], 0.0
    for gap in ((0.0, -1.1e-16, 2.2e-16, -1e-11) if full else (0.0, -1.1e-16)):
        for approaching in (True, False):
            sc = _scene(particles=2, volume_fraction=0.01)
            L = sc.box_length
            pos = np.array([[L / 2, L / 2], [L / 2 + 1.0 + gap, L / 2]])
            s = 1.0 if approaching else -1.0
            vel = np.array([[s, 0.3], [-s, -0.3]])
            e = _fast(sc, pos, vel)
            e.advance(1.0, 5)
            log = e.event_log()
            if approaching and not (len(log) == 1 and log[0][2] == 0.0):
                bad_approach.append(f"gap {gap:g} approaching: {log[:2]}")
            if not approaching and log:
                bad_separate.append(f"gap {gap:g} separating collided: {log[:2]}")
            overlap = max(overlap, 1.0 - _min_distance(e))
    checks = [
        Check("approaching pairs at contact not colliding exactly once at t = 0",
              len(bad_approach), 0, EXACT),
        Check("separating pairs at contact that collided", len(bad_separate), 0, EXACT),
        Check("largest overlap after the run", overlap, 1e-10, OVERLAP),
    ]
    return Result("wrong events for pairs starting at contact", checks,
                  note="; ".join(bad_approach + bad_separate) or
                  "approaching pairs collide at t = 0 exactly once; separating pairs never")


# ---- 4. deep cooling ---------------------------------------------------------------------------
def deep_cooling(full: bool) -> Result:
    # (a) the engine has no absolute scale: velocities times 2^-40 (exact in binary) give the
    # same events at times times 2^40, bit for bit
    sc = scene_from_dict(dict(dimension=3, particles=200, volume_fraction=0.1, restitution=0.7,
                              tangential_restitution=0.4, equilibration=5))
    a = FastEngine(sc, log_capacity=20000)
    a.start()
    pos = (a.state.x + a.state.v * (a.time - a.state.clock)).T % a.L
    vel = a.state.v.T.copy()
    runs = []
    for scale in (1.0, 2.0 ** -40):
        e = _fast(sc, pos, vel * scale, log=20000)
        e.advance(math.inf, 20000 if full else 5000)
        runs.append(e.event_log())
    other_pairs = sum(p[:2] != q[:2] for p, q in zip(runs[0], runs[1])) + abs(len(runs[0]) - len(runs[1]))
    rel = max(abs(t1 * 2.0 ** -40 / t0 - 1) for (_, _, t0), (_, _, t1) in zip(runs[0], runs[1]) if t0 > 0)
    # (b) physics: a dilute rough gas cooled to T = 1e-12 (full) or 1e-8: T/R settles at a
    # constant and T decays as tau^-2
    N = 2000 if full else 300
    sc2 = scene_from_dict(dict(dimension=3, particles=N, volume_fraction=0.02, restitution=0.6,
                               tangential_restitution=0.3, stop={"temperature": 1e-12 if full else 1e-8},
                               sampling={"first": 0.01, "per_decade": 5}))
    df = Runner(sc2).run().samples
    late = df.iloc[-4:]
    slope = np.polyfit(np.log(late["tau"]), np.log(late["T"]), 1)[0]
    ratio = (late["T"] / late["R"]).to_numpy()
    spread = float(np.ptp(ratio) / ratio.mean())
    K = theory.constants(3, 0.6, 0.3).K
    checks = [
        Check("relative change of event times when velocities shrink by 2^-40", rel, 0.0,
              EXACT_FLOAT + " (scaling by a power of 2 is exact in binary, barring underflow)",
              relation="=="),
        Check("collisions with other pairs (or count) after the 2^-40 scaling", other_pairs, 0,
              EXACT_FLOAT),
        Check("|d ln T / d ln tau + 2| over the last 4 samples", abs(slope + 2), 0.15,
              "physics: Eq. (19) decays as tau^-2 at late times; 0.15 is a chosen bound that "
              "covers the scatter of a 4-sample fit at N = 300 (measured |slope + 2| ~ 0.05)"),
        Check("spread (max - min) / mean of T/R over the last 4 samples", spread, 0.2,
              "physics: T/R tends to a constant (Sec. III); 0.2 is a chosen bound that covers "
              "the sample-to-sample noise of T/R at N = 300 (~5-10 %)"),
    ]
    return Result("relative change of event times when velocities shrink by 2^-40", checks,
                  note=f"same collisions: {other_pairs == 0}; cooled to T = {df['T'].iloc[-1]:.2g} at "
                       f"tau = {df['tau'].iloc[-1]:.3g}: slope d ln T/d ln tau = {slope:.3f} (-2), "
                       f"late T/R = {ratio.mean():.3f} (K of Eq. 22: {K:.3f}, the HCS ansatz)",
                  extra={"slope": slope, "T_over_R": float(ratio.mean()), "K": K})


# ---- 5. nearly smooth and perfectly rough ------------------------------------------------------
def nearly_smooth_and_perfectly_rough(full: bool) -> Result:
    n_coll = 1_000_000 if full else 100_000
    sc = scene_from_dict(dict(dimension=3, particles=500, volume_fraction=0.1, restitution=1.0,
                              tangential_restitution=1.0, equilibration=5))
    e = FastEngine(sc)
    e.start()
    e.state.spin[:] = np.random.default_rng(1).standard_normal(e.state.spin.shape) / math.sqrt(e.I)
    E0 = _energy(e)
    e.advance(math.inf, n_coll)
    drift = abs(_energy(e) / E0 - 1)
    # nearly smooth (beta = -0.999): the intermediate regime of Eq. (25) against the theory
    sm = scene_from_dict(dict(dimension=3, particles=1331 if full else 500, volume_fraction=0.087,
                              restitution=0.6, tangential_restitution=-0.999,
                              stop={"temperature": 1e-5}))
    df = Runner(sm).run().samples
    c = theory.constants(3, 0.6, -0.999)
    window = df[(df["tau"] * c.A > 3) & (df["tau"] * c.A < 300)]
    th = theory.solve(3, 0.6, -0.999, window["tau"].to_numpy(), solver="exact")
    dev = float(np.max(np.abs(window["R"].to_numpy() / th["R"].to_numpy() - 1)))
    slope = np.polyfit(np.log(window["tau"]), np.log(window["R"]), 1)[0]
    checks = [
        Check(f"energy drift, r = 1, beta = 1, {n_coll:.0e} collisions", drift, 1e-10,
              "round-off: a random walk of ~1e-16 per collision gives ~1e-13 after 1e6 "
              "collisions; 1e-10 is a loose bound that any systematic leak would exceed"),
        Check("largest relative deviation of R from the theory, beta = -0.999, 3 < A tau < 300",
              dev, 0.25,
              "physics: the theory neglects velocity correlations and finite N (500 particles); "
              "a chosen bound, the regime of Eq. (25) is a power law that a wrong collision "
              "rule misses by factors"),
    ]
    return Result(f"energy drift, r = 1, beta = 1, {n_coll:.0e} collisions", checks,
                  note=f"beta = -0.999, r = 0.6 (Eq. 25 regime, alpha = {c.alpha:.4f}): R slope "
                       f"{slope:.3f}, largest deviation of R from the theory {dev:.3f}")


# ---- 6. tiny and awkward systems ---------------------------------------------------------------
def _crosscheck_measure(r) -> float:
    """0.0 if the engines agree bit for bit, the largest relative time difference if only
    times differ, inf if pairs or energies.csv differ."""
    if not r.same_pairs or not r.identical_energies_csv:
        return math.inf
    return r.max_time_rel


def tiny_systems(full: bool) -> Result:
    checks, problems = [], []
    for dim, N in ((2, 2), (2, 3), (3, 2), (3, 3)):
        rho = 0.25 if dim == 2 else 0.05
        sc = scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=0.9,
                                  tangential_restitution=0.5,
                                  stop={"temperature": 1e-10, "time": 1e12}))
        r = compare_engines(sc, 2000 if full else 300)
        checks.append(Check(f"{dim}D N = {N}: fast against reference (0 = bit for bit, inf = "
                            "other pairs or energies.csv)", _crosscheck_measure(r), 0.0,
                            EXACT_FLOAT, relation="=="))
        if not r.passed():
            problems.append(f"{dim}D N={N}: engines differ")
    lim = max_volume_fraction(2, 100)
    sc = scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.999 * lim,
                              restitution=0.9, stop={"collisions_per_particle": 10}))
    r = compare_engines(sc, 500)
    checks.append(Check("2D N = 100 at 0.999 of the placement limit: fast against reference",
                        _crosscheck_measure(r), 0.0, EXACT_FLOAT, relation="=="))
    if not r.passed():
        problems.append("near the placement limit: engines differ")
    try:
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=1.001 * lim))
        accepted = 1
        problems.append("a density past the placement limit was accepted")
    except SceneError:
        accepted = 0
    checks.append(Check("density past the placement limit accepted", accepted, 0, EXACT))
    failures = sum(not c.passed for c in checks)
    checks.insert(0, Check("failures among N = 2, 3 and near-limit densities", failures, 0, EXACT))
    return Result("failures among N = 2, 3 and near-limit densities", checks,
                  note="; ".join(problems) or "N = 2, 3 (all-pairs mode) and rho = 0.999 of the "
                                               "lattice limit agree with the reference bit for bit; "
                                               "past it: a clear error")


# ---- 7. long absolute times --------------------------------------------------------------------
def _chain_at(t1: float, tc: float, engine_cls):
    """Three disks on a line: A hits B at t1; B, one ulp of its position from C, hits C
    2.2e-16 / (0.95 * 8 / t1) = 2.9e-17 t1 later: within t_c of its first collision if t_c
    exceeds that, and then the t_c model must make the second collision elastic.  Returns (elastic_by_contact_time, the log, the
    relative error of the energy ledger, the largest momentum change / |P|)."""
    sc = _scene(dimension=2, particles=3, volume_fraction=3 * math.pi / 4 / 400, restitution=0.9,
                tangential_restitution=-1.0, contact_time=tc)
    L = sc.box_length  # 20
    y, xb, s = L / 2, 0.5, 8.0
    xc = float(np.nextafter(xb + 1.0, 2.0))
    pos = np.array([[(xb - 1.0 - s) % L, y], [xb, y], [xc, y]])
    u = s / t1                       # A travels s (through the periodic boundary) to touch B at t1
    vel = np.array([[u, 0.0], [0.0, 0.0], [0.0, 0.0]])
    e = engine_cls(sc, log_capacity=8)
    e.start_from(pos, vel)
    e.advance(math.inf, 2)
    v = e.snapshot().velocities
    P0, P1 = vel.sum(axis=0), v.sum(axis=0)
    # the ledger: A-B loses the energy of the rule at r = 0.9, B-C (elastic by t_c) none
    dE = physics.collision_energy_change(u * u, 0.0, 0.9, -1.0, sc.q)
    E0, E1 = 0.5 * float(np.sum(vel ** 2)), 0.5 * float(np.sum(v ** 2))
    return (e.counters()["elastic_by_contact_time"], e.event_log(), abs(E1 - E0 - dE) / E0,
            float(np.linalg.norm(P1 - P0) / np.linalg.norm(P0)))


def long_times(full: bool) -> Result:
    # (a) a freely cooling gas run to t = 1e15 (full: 1e18), far beyond t = 1e12 where t_last + dt
    # keeps only a few digits of dt; velocities shrink as 1/t, so event times keep their
    # relative resolution and the gas goes on cooling as tau^-2
    N, t_end = (1000, 1e18) if full else (200, 1e15)
    sc = scene_from_dict(dict(dimension=3, particles=N, volume_fraction=0.02, restitution=0.6,
                              tangential_restitution=0.3, stop={"temperature": 1e-60, "time": t_end},
                              sampling={"first": 0.01, "per_decade": 2}))
    e = FastEngine(sc, log_capacity=200_000 if full else 50_000)
    tr = Runner(sc, engine=e).run()
    df = tr.samples
    want = np.asarray(sc.sample_times(), float)
    want = want[want <= t_end]
    t_col = df["t"].to_numpy()
    sample_mismatch = (int(np.sum(t_col != want[:len(t_col)])) + abs(len(t_col) - len(want))
                       + int(np.sum(np.diff(t_col) <= 0)))
    log_t = np.array([t for *_, t in e.event_log()])
    backwards = int(np.sum(np.diff(log_t) < 0))
    late = df[df["t"] >= 1e9]
    fit_T, cov_T = np.polyfit(np.log(late["tau"]), np.log(late["T"]), 1, cov=True)
    fit_R = np.polyfit(np.log(late["tau"]), np.log(late["R"]), 1)
    snap = e.snapshot()
    P = snap.velocities.sum(axis=0)
    cm_fraction = float(P @ P / N / np.sum(snap.velocities ** 2))
    # (b) the t_c model at t = 1.5 * 2^46 ~ 1e14, where ulp(t) = 2^-6: a collision 3e-3 after
    # the last one, within t_c = 5e-3 < ulp(t) / 2, must be elastic; and at t = 1.5 (control)
    t1, tc = 1.5 * 2.0 ** 46, 5e-3
    missed, ledger, dp, logs = 0, 0.0, 0.0, []
    for cls in (FastEngine, ReferenceEngine):
        for at in (1.5, t1):
            n_tc, log, err, dpi = _chain_at(at, tc, cls)
            missed += (len(log) == 2) - n_tc
            ledger, dp = max(ledger, err), max(dp, dpi)
            logs.append((cls.name, at, log))
    order = sum(not (len(log) == 2 and log[0][:2] == (0, 1) and log[1][:2] == (1, 2)
                     and log[1][2] >= log[0][2]) for _, at, log in logs)
    checks = [
        Check(f"collisions within t_c = {tc:g} of the last not made elastic at t = 1.5 and "
              "1.5 * 2^46 (where t_c < ulp(t) / 2)", missed, 0,
              "exact: the t_c model (Sec. IV) makes every collision within t_c of a particle's "
              "last one elastic; both engines"),
        Check("events of the three-disk chain not (A, B) at t1 then (B, C) no earlier", order, 0, EXACT),
        Check("energy ledger of the chain / E (the rule at r = 0.9, then elastic)", ledger, 1e-13,
              "round-off: ~450 ulp of E, as for grazing collisions"),
        Check("change of total momentum of the chain / |P|", dp, 1e-15,
              "round-off: a few ulp of |P| (two collisions, each exact in momentum up to one "
              "rounding per component)"),
        Check(f"samples whose t differs from the scene's sample times (to t = {t_end:.0e})",
              sample_mismatch, 0, EXACT + " (sample times are computed, never accumulated)"),
        Check("collision times going backwards in the event log", backwards, 0,
              EXACT + " (the clock is monotone; a collision is never before the last one)"),
        Check("|d ln T / d ln tau + 2| over t >= 1e9", abs(fit_T[0] + 2), 0.1,
              f"physics: Eq. (19) decays as tau^-2; the fit over {len(late)} samples of "
              f"{np.log10(late['t'].iloc[-1] / late['t'].iloc[0]):.0f} decades has a standard "
              f"error of {math.sqrt(cov_T[0, 0]):.3f}, 0.1 is ~10 of them"),
        Check("|d ln R / d ln tau + 2| over t >= 1e9", abs(fit_R[0] + 2), 0.1,
              "physics: R decays as tau^-2 with T (T/R constant); as for T"),
        Check("kinetic energy of the centre of mass / kinetic energy at the end", cm_fraction, 1e-3,
              "bias: T is the mean square velocity without the mean subtracted, so round-off "
              "accumulated in the total momentum (while v shrinks as 1/t) biases T by this "
              "fraction; 1e-3 is below the statistical error of a sample"),
    ]
    return Result("collisions within t_c not made elastic at t = 1.5 * 2^46 ~ 1e14", checks,
                  note=f"cooled to t = {df['t'].iloc[-1]:.0e}, T = {df['T'].iloc[-1]:.2g} "
                       f"({e.collisions} collisions, {2 * e.collisions / N:.0f} per particle): "
                       f"slopes T {fit_T[0]:.3f}, R {fit_R[0]:.3f}; centre-of-mass share "
                       f"{cm_fraction:.1e}.  Limit: a collision time resolves only ulp(t) = "
                       f"t * 2.2e-16; the t_c model compares t - t_c with the last collision, "
                       f"which rounds to t once t_c < ulp(t)/2 (t > ~ t_c / 1.1e-16)",
                  extra={"chain_logs": logs})


# ---- 8. theory far from the paper --------------------------------------------------------------
def theory_extremes(full: bool) -> Result:
    taus = np.logspace(-3, 10 if full else 8, 40)
    worst = 0.0
    cases = [(2, 0.9, 0.3, 1e-6, 1.0), (3, 0.9, 0.3, 1.0, 1e-9), (2, 0.0, 0.5, 1.0, 0.0),
             (3, 0.0, -0.5, 1.0, 0.0), (3, 0.5, 0.9, 1.0, 20.0)]
    for dim, r, beta, T0, R0 in cases:
        ex = theory.solve(dim, r, beta, taus, solver="exact", T0=T0, R0=R0)
        for s in ("heyoka", "scipy"):
            o = theory.solve(dim, r, beta, taus, solver=s, T0=T0, R0=R0, rtol=1e-13)
            for col in ("T", "R"):
                ref = ex[col].to_numpy()
                m = ref != 0
                worst = max(worst, float(np.max(np.abs(o[col].to_numpy()[m] / ref[m] - 1))))
    # a crossing of two cooling curves (the ingredient of the Mpemba-like effect of rough gases):
    # a translationally colder gas with rotational energy stored overtakes a hotter one
    a = theory.solve(3, 0.9, 0.5, taus, solver="exact", T0=1.0, R0=0.0)["T"].to_numpy()
    b = theory.solve(3, 0.9, 0.5, taus, solver="exact", T0=0.8, R0=3.0)["T"].to_numpy()
    cross = np.flatnonzero(np.diff(np.sign(b - a)))
    disagree = 0
    for s in ("heyoka", "scipy"):
        a2 = theory.solve(3, 0.9, 0.5, taus, solver=s, T0=1.0, R0=0.0, rtol=1e-13)["T"].to_numpy()
        b2 = theory.solve(3, 0.9, 0.5, taus, solver=s, T0=0.8, R0=3.0, rtol=1e-13)["T"].to_numpy()
        disagree += not np.array_equal(np.flatnonzero(np.diff(np.sign(b2 - a2))), cross)
    checks = [
        Check("largest relative error of heyoka and scipy against the exact solution", worst, 1e-10,
              "numerics: integrators at local tolerance 1e-13 accumulate up to ~2e-10 of global "
              "error over the slowest relaxations (tests/test_theory.py); 1e-10 for these cases"),
        Check("crossings of the two cooling curves found by the exact solution", len(cross), 1,
              "physics: a rotationally hot, translationally colder gas overtakes a hotter one "
              "(rough gases, the Mpemba-like effect): at least one crossing", relation=">="),
        Check("solvers placing the crossing in another interval than the exact solution",
              disagree, 0, EXACT),
    ]
    return Result("largest relative error of heyoka and scipy against the exact solution", checks,
                  note=f"R0 >> T0, T0 >> R0, r = 0, tau to {taus[-1]:.0e}; crossing of two cooling "
                       f"curves at tau ~ {taus[cross[0]] if len(cross) else float('nan'):.3g} found "
                       f"by all three solvers" if len(cross) else "no crossing found")


# ---- 9. invalid states ------------------------------------------------------------------------
def invalid_states(full: bool) -> Result:
    sc = _scene(dimension=3, particles=3, volume_fraction=0.01)
    L = sc.box_length
    good = np.array([[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [5.0, 1.0, 1.0]])
    vel = np.zeros((3, 3))
    vel[0, 0] = 1.0
    bad_states = []
    v = vel.copy(); v[1, 2] = np.nan; bad_states.append(("NaN velocity", good, v))
    v = vel.copy(); v[2, 0] = np.inf; bad_states.append(("infinite velocity", good, v))
    p = good.copy(); p[1] = [1.5, 1.0, 1.0]; bad_states.append(("overlap", p, vel))
    p = good.copy(); p[2, 0] = L + 1.0; bad_states.append(("outside the box", p, vel))
    checks = []
    for label, pos, v in bad_states:
        accepted = 0
        for make in (lambda: _fast(sc, pos, v), lambda: ReferenceEngine(sc).start_from(pos, v)):
            try:
                make()
                accepted += 1
            except InvalidStateError:
                pass
        checks.append(Check(f"{label}: engines accepting it (of 2)", accepted, 0, EXACT))
    total = sum(c.measured for c in checks)
    checks.insert(0, Check("invalid states accepted (NaN, inf, overlap, outside the box; both engines)",
                           total, 0, EXACT))
    return Result("invalid states accepted (NaN, inf, overlap, outside the box; both engines)",
                  checks, note="refused with a message naming the particle, before the first "
                               "event; a checkpoint is checked the same way on resume")


CASES = {
    "inelastic_collapse": inelastic_collapse,
    "grazing_contacts": grazing,
    "start_at_contact": at_contact,
    "deep_cooling": deep_cooling,
    "nearly_smooth_and_perfectly_rough": nearly_smooth_and_perfectly_rough,
    "tiny_systems": tiny_systems,
    "long_absolute_times": long_times,
    "theory_extremes": theory_extremes,
    "invalid_states": invalid_states,
}


def _run_case(name: str, full: bool) -> Result:
    t0 = time.perf_counter()
    try:
        r = CASES[name](full)
    except Exception as e:  # noqa: BLE001 -- a crash is a failed case, reported as such
        r = Result("crashed", [Check("crashed", math.nan, math.nan, "a case must run to its end")],
                   note=f"{type(e).__name__}: {e}")
    r.seconds = time.perf_counter() - t0
    return r


def run_catalogue(full: bool = False, names=None) -> pd.DataFrame:
    """One row per case: case, measured and tolerance (of the headline check), passed (every
    check), seconds, what, note; ``checks`` holds the list of every check as a dict (check,
    measured, relation, tolerance, tolerance_source, passed) and ``failed`` the names of the
    failed ones, joined by '; '."""
    rows = []
    for name in names or CASES:
        r = _run_case(name, full)
        rows.append(dict(case=name, measured=r.measured, tolerance=r.tolerance, passed=r.passed,
                         seconds=r.seconds, what=r.what, note=r.note,
                         checks=[c.as_dict() for c in r.checks], failed="; ".join(r.failed())))
    return pd.DataFrame(rows)


def checks_table(catalogue: pd.DataFrame) -> pd.DataFrame:
    """Every check of a :func:`run_catalogue` table, one row each: case, check, measured,
    relation, tolerance, tolerance_source, passed."""
    rows = [dict(case=row.case, **c) for row in catalogue.itertuples() for c in row.checks]
    return pd.DataFrame(rows, columns=["case", "check", "measured", "relation", "tolerance",
                                       "tolerance_source", "passed"])
