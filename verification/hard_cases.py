"""The hard-case catalogue: named cases that must stay numerically stable.

Every case has a small version (in the test suite) and a full version (in the report); each
returns what it measured, its tolerance and whether it passed; :func:`run_catalogue` adds the
wall time.  Where a case meets a real limit, it says so in its ``note`` and the engine refuses
that input clearly instead of producing wrong numbers.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from roughgas import theory
from roughgas.core.scene import SceneError, max_volume_fraction, scene_from_dict

__all__ = ["CASES", "run_catalogue", "Result"]


@dataclass
class Result:
    measured: float
    tolerance: float
    passed: bool
    what: str
    note: str = ""
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def _scene(**kw):
    base = dict(dimension=2, particles=2, volume_fraction=0.01, restitution=0.9,
                tangential_restitution=0.0, equilibration=0,
                stop={"temperature": 1e-300, "collisions_per_particle": 1e300, "time": 1e300})
    base.update(kw)
    return scene_from_dict(base)


def _fast(sc, pos, vel, spin=None, log=64):
    from roughgas import fast
    e = fast.FastEngine(sc, log_capacity=log)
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
    from roughgas.runner import InelasticCollapse, Runner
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
    ok = detected and "inelastic collapse" in msg and reached and frac <= 1e-3
    return Result(frac, 1e-3, ok, "fraction of collisions made elastic by t_c = 1e-5 at r = 0.99",
                  note=f"rho = 0.5, r = 0.2 without t_c: collapse detected in {detect_s:.2f} s "
                       f"({msg[:60]}...); with t_c = 1e-4 the run reaches its stop condition "
                       f"({stopped_by}, T = {tr.samples['T'].iloc[-1]:.2g}): {reached}")


# ---- 2. grazing contacts -----------------------------------------------------------------------
def grazing(full: bool) -> Result:
    from roughgas.core import physics
    worst, problems = 0.0, []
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
                problems.append(f"b = 1{sign * delta:+g}: {'hit' if hit else 'missed'}")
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
                if _min_distance(e) < 1.0 - 1e-10:
                    problems.append(f"overlap after b = {b!r}")
                # no second collision at the same contact: the next one needs a box crossing
                e.advance(t + (L - 2.5) / 2.0, 2)
                if e.collisions > 1:
                    problems.append(f"double collision at b = {b!r}")
    return Result(worst, 1e-13, worst <= 1e-13 and not problems,
                  "energy accounting error of grazing collisions / E (impact parameter 1 - 1e-12)",
                  note="; ".join(problems) or f"impact parameters 1 -+ {offsets}: hits and misses as exact")


# ---- 3. starting at contact --------------------------------------------------------------------
def at_contact(full: bool) -> Result:
    problems = []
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
                problems.append(f"gap {gap:g} approaching: {log[:2]}")
            if not approaching and log:
                problems.append(f"gap {gap:g} separating collided: {log[:2]}")
            if _min_distance(e) < 1.0 - 1e-10:
                problems.append(f"gap {gap:g}: overlap")
    return Result(len(problems), 0, not problems, "wrong events for pairs starting at contact",
                  note="; ".join(problems) or "approaching pairs collide at t = 0 exactly once; "
                                               "separating pairs never")


# ---- 4. deep cooling ---------------------------------------------------------------------------
def deep_cooling(full: bool) -> Result:
    from roughgas import fast
    from roughgas.runner import Runner
    # (a) the engine has no absolute scale: velocities times 2^-40 (exact in binary) give the
    # same events at times times 2^40, bit for bit
    sc = scene_from_dict(dict(dimension=3, particles=200, volume_fraction=0.1, restitution=0.7,
                              tangential_restitution=0.4, equilibration=5))
    a = fast.FastEngine(sc, log_capacity=20000)
    a.start()
    pos = (a.state.x + a.state.v * (a.time - a.state.clock)).T % a.L
    vel = a.state.v.T.copy()
    runs = []
    for scale in (1.0, 2.0 ** -40):
        e = _fast(sc, pos, vel * scale, log=20000)
        e.advance(math.inf, 20000 if full else 5000)
        runs.append(e.event_log())
    same_pairs = [p[:2] for p in runs[0]] == [p[:2] for p in runs[1]]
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
    K = theory.constants(3, 0.6, 0.3).K
    ok = same_pairs and rel == 0.0 and abs(slope + 2) < 0.15 and np.ptp(ratio) / ratio.mean() < 0.2
    return Result(rel, 0.0, ok, "relative change of event times when velocities shrink by 2^-40",
                  note=f"same collisions: {same_pairs}; cooled to T = {df['T'].iloc[-1]:.2g} at "
                       f"tau = {df['tau'].iloc[-1]:.3g}: slope d ln T/d ln tau = {slope:.3f} (-2), "
                       f"late T/R = {ratio.mean():.3f} (K of Eq. 22: {K:.3f}, the HCS ansatz)",
                  extra={"slope": slope, "T_over_R": float(ratio.mean()), "K": K})


# ---- 5. nearly smooth and perfectly rough ------------------------------------------------------
def nearly_smooth_and_perfectly_rough(full: bool) -> Result:
    from roughgas import fast
    n_coll = 1_000_000 if full else 100_000
    sc = scene_from_dict(dict(dimension=3, particles=500, volume_fraction=0.1, restitution=1.0,
                              tangential_restitution=1.0, equilibration=5))
    e = fast.FastEngine(sc)

    e.start()
    e.state.spin[:] = np.random.default_rng(1).standard_normal(e.state.spin.shape) / math.sqrt(e.I)
    E0 = _energy(e)
    e.advance(math.inf, n_coll)
    drift = abs(_energy(e) / E0 - 1)
    # nearly smooth (beta = -0.999): the intermediate regime of Eq. (25) against the theory
    from roughgas.runner import Runner
    sm = scene_from_dict(dict(dimension=3, particles=1331 if full else 500, volume_fraction=0.087,
                              restitution=0.6, tangential_restitution=-0.999,
                              stop={"temperature": 1e-5}))
    df = Runner(sm).run().samples
    c = theory.constants(3, 0.6, -0.999)
    window = df[(df["tau"] * c.A > 3) & (df["tau"] * c.A < 300)]
    th = theory.solve(3, 0.6, -0.999, window["tau"].to_numpy(), solver="exact")
    dev = float(np.max(np.abs(window["R"].to_numpy() / th["R"].to_numpy() - 1)))
    slope = np.polyfit(np.log(window["tau"]), np.log(window["R"]), 1)[0]
    ok = drift <= 1e-10 and dev < 0.25
    return Result(drift, 1e-10, ok, f"energy drift, r = 1, beta = 1, {n_coll:.0e} collisions",
                  note=f"beta = -0.999, r = 0.6 (Eq. 25 regime, alpha = {c.alpha:.4f}): R slope "
                       f"{slope:.3f}, largest deviation of R from the theory {dev:.3f}")


# ---- 6. tiny and awkward systems ---------------------------------------------------------------
def tiny_systems(full: bool) -> Result:
    from roughgas.verification.crosscheck import compare_engines
    problems = []
    for dim, N in ((2, 2), (2, 3), (3, 2), (3, 3)):
        rho = 0.25 if dim == 2 else 0.05
        sc = scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=0.9,
                                  tangential_restitution=0.5,
                                  stop={"temperature": 1e-10, "time": 1e12}))
        r = compare_engines(sc, 2000 if full else 300)
        if not r.passed():
            problems.append(f"{dim}D N={N}: engines differ")
    lim = max_volume_fraction(2, 100)
    sc = scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.999 * lim,
                              restitution=0.9, stop={"collisions_per_particle": 10}))
    r = compare_engines(sc, 500)
    if not r.passed():
        problems.append("near the placement limit: engines differ")
    try:
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=1.001 * lim))
        problems.append("a density past the placement limit was accepted")
    except SceneError:
        pass
    return Result(len(problems), 0, not problems, "failures among N = 2, 3 and near-limit densities",
                  note="; ".join(problems) or "N = 2, 3 (all-pairs mode) and rho = 0.999 of the "
                                               "lattice limit agree with the reference; past it: a clear error")


# ---- 7. long absolute times --------------------------------------------------------------------
def long_times(full: bool) -> Result:
    r = deep_cooling(False) if not full else deep_cooling(True)
    return Result(r.measured, 0.0, r.passed and r.measured == 0.0,
                  "relative change of event times at t ~ 2^40 times larger",
                  note="event times are absolute floats with relative resolution; a freely cooling "
                       "gas collides at intervals that grow with t, so t up to 1e9 and beyond keeps "
                       "its resolution (the 2^40 scaling test is exact).  Limit: a gas kept hot "
                       "until t = 1e9 would resolve event times only to 1e9 * 2.2e-16")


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
    for s in ("heyoka", "scipy"):
        a2 = theory.solve(3, 0.9, 0.5, taus, solver=s, T0=1.0, R0=0.0, rtol=1e-13)["T"].to_numpy()
        b2 = theory.solve(3, 0.9, 0.5, taus, solver=s, T0=0.8, R0=3.0, rtol=1e-13)["T"].to_numpy()
        if not np.array_equal(np.flatnonzero(np.diff(np.sign(b2 - a2))), cross):
            worst = math.inf
    return Result(worst, 1e-10, worst <= 1e-10 and len(cross) > 0,
                  "largest relative error of heyoka and scipy against the exact solution",
                  note=f"R0 >> T0, T0 >> R0, r = 0, tau to {taus[-1]:.0e}; crossing of two cooling "
                       f"curves at tau ~ {taus[cross[0]] if len(cross) else float('nan'):.3g} found "
                       f"by all three solvers" if len(cross) else "no crossing found")


# ---- 9. invalid states ------------------------------------------------------------------------
def invalid_states(full: bool) -> Result:
    from roughgas import reference
    from roughgas.core.initial import InvalidStateError
    refused, tried = 0, 0
    sc = _scene(dimension=3, particles=3, volume_fraction=0.01)
    L = sc.box_length
    good = np.array([[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [5.0, 1.0, 1.0]])
    vel = np.zeros((3, 3))
    vel[0, 0] = 1.0
    bad_states = []
    v = vel.copy(); v[1, 2] = np.nan; bad_states.append((good, v))
    v = vel.copy(); v[2, 0] = np.inf; bad_states.append((good, v))
    p = good.copy(); p[1] = [1.5, 1.0, 1.0]; bad_states.append((p, vel))
    p = good.copy(); p[2, 0] = L + 1.0; bad_states.append((p, vel))
    for pos, v in bad_states:
        for make in (lambda: _fast(sc, pos, v), lambda: reference.ReferenceEngine(sc).start_from(pos, v)):
            tried += 1
            try:
                make()
            except InvalidStateError:
                refused += 1
    return Result(tried - refused, 0, refused == tried,
                  "invalid states accepted (NaN, inf, overlap, outside the box; both engines)",
                  note="refused with a message naming the particle, before the first event; a "
                       "checkpoint is checked the same way on resume")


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


def run_catalogue(full: bool = False, names=None) -> pd.DataFrame:
    rows = []
    for name in names or CASES:
        t0 = time.perf_counter()
        try:
            r = CASES[name](full)
        except Exception as e:  # noqa: BLE001 -- a crash is a failed case, reported as such
            r = Result(math.nan, math.nan, False, "crashed", note=f"{type(e).__name__}: {e}")
        r.seconds = time.perf_counter() - t0
        rows.append(dict(case=name, measured=r.measured, tolerance=r.tolerance, passed=r.passed,
                         seconds=r.seconds, what=r.what, note=r.note))
    return pd.DataFrame(rows)
