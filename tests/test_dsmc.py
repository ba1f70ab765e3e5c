"""The DSMC engine (issue 14): the interface contracts, exact conservation, the Enskog collision
frequency, reproducibility across chunk and checkpoint boundaries, and the gap to the Gaussian
theory where it is known.  The long statistical checks are behind ``-m validation``."""
import copy
import math
import subprocess
import sys

import numpy as np
import pytest

from roughgas import theory
from roughgas.cli import main
from roughgas.core.engine import COUNTERS, state_from_arrays, state_to_arrays
from roughgas.core.scene import SceneError, scene_from_dict
from roughgas.core.units import moment_of_inertia
from roughgas.dsmc import kernels as K
from roughgas.dsmc.engine import DSMCEngine, contact_g, time_scale
from roughgas.engines import ENGINES
from roughgas.runner import Interrupted, Runner, load_checkpoint
from roughgas.verification.sonine_smooth import smooth_hcs, van_noije_ernst_a2

EPS = np.finfo(float).eps


def scene(dim=3, N=200, rho=0.1, r=0.9, beta=0.0, seed=1, equilibration=2.0, **kw):
    stop = kw.pop("stop", {"temperature": 1e-300, "time": 1e300})
    return scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
                                tangential_restitution=beta, seed=seed,
                                equilibration=equilibration, stop=stop, **kw))


def started(sc):
    e = DSMCEngine(sc)
    e.start()
    return e


def a20(snap):
    """(D/(D+2)) <v^4>/<v^2>^2 - 1, velocities relative to the centre of mass."""
    return a20_of(snap.velocities)


def a20_of(vel):
    """a20 of an (N, D) array of velocities (any common scale: a20 is scale-free)."""
    v = vel - vel.mean(axis=0)
    D = v.shape[1]
    v2 = np.sum(v * v, axis=1)
    return D / (D + 2) * np.mean(v2 * v2) / np.mean(v2) ** 2 - 1.0




# ------------------------------------------------------------------ contracts --
def test_registered_and_the_time_scale_is_the_theorys():
    assert ENGINES["dsmc"] is DSMCEngine
    for D in (2, 3):
        for rho in (0.0, 0.0021, 0.01, 0.1, 0.25, 0.4):
            assert time_scale(D, rho) == theory.time_scale(D, rho)
            assert contact_g(D, rho) == theory.contact_g(D, rho)


def test_the_t_c_model_is_refused_in_one_line(tmp_path):
    with pytest.raises(SceneError, match="contact_time"):
        DSMCEngine(scene(contact_time=1e-3))
    p = subprocess.run([sys.executable, "-m", "roughgas", "run", "--engine", "dsmc", "--out",
                        str(tmp_path / "o"), "--quiet", "--set", "contact_time=1e-3", "--set", "particles=50"],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("roughgas: error: contact_time"), p.stderr


def test_quench_and_state_layout():
    sc = scene(dim=3, N=300, equilibration=3.0)
    e = started(sc)
    s = e.snapshot()
    assert e.time == 0.0 and e.collisions == 0
    assert e.counters()["equilibration_collisions"] == round(3.0 * 300 / 2)
    T = np.sum(s.velocities ** 2) / (300 * 3)
    assert abs(T - 1.0) < 1e-14 and np.all(s.spins == 0.0)
    # positions are placeholders: distinct lattice sites inside the box
    assert s.positions.shape == (300, 3) and np.all((s.positions >= 0) & (s.positions < s.box))
    assert len(np.unique(s.positions, axis=0)) == 300
    # the packed record of velocities, spins and count: 64 bytes per particle in 3D (one of
    # padding), then the float32 speed bounds; rng (main stream, trial and candidate counters
    # and keys), ints (with the sum of the bounds), reals, counters
    assert e.state_nbytes() == 300 * (64 + 4) + 8 * (5 + 7 + 6 + len(COUNTERS))


def test_random_numbers_uniform_indices_and_the_flux_weighted_normal():
    """Lemire's indices are uniform (chi-square at 5 sigma); the normals approach (g.n < 0),
    are unit vectors, and have the flux weight: E|ghat.n| = pi/4 (2D, density cos/2 on
    (-pi/2, pi/2)), 2/3 (3D, density 2 mu on (0, 1)), and isotropic tangential parts."""
    rng = K.seed_state(7)
    n = 37
    out = np.zeros(370_000, np.int64)
    K.sample_indices(rng, n, K.lemire_threshold(n), out)
    counts = np.bincount(out, minlength=n)
    chi2 = np.sum((counts - 10_000) ** 2 / 10_000)
    assert out.min() == 0 and out.max() == n - 1
    assert abs(chi2 - (n - 1)) < 5 * math.sqrt(2 * (n - 1))
    M = 200_000
    for D, mean_mu in ((2, math.pi / 4), (3, 2 / 3)):
        g = np.array([0.3, -1.1, 0.7][:D])
        nn = np.zeros((M, D))
        K.sample_normals(rng, g, nn)
        mu = -(nn @ g) / np.linalg.norm(g)
        assert np.all(mu >= 0.0)
        assert np.max(np.abs(np.linalg.norm(nn, axis=1) - 1.0)) < 4 * EPS
        sd = math.sqrt(np.var(mu) / M)
        assert abs(mu.mean() - mean_mu) < 5 * sd
        assert abs(np.mean(mu * mu) - (2 / 3 if D == 2 else 0.5)) < 5 * math.sqrt(np.var(mu * mu) / M)
        # the tangential part has mean zero
        t = nn + mu[:, None] * g / np.linalg.norm(g)
        assert np.all(np.abs(t.mean(axis=0)) < 5 * t.std(axis=0) / math.sqrt(M) + 1e-12)


# ------------------------------------------------------------------ conservation --
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("r,beta", [(1.0, -1.0), (1.0, 1.0), (0.8, 0.3)])
def test_momentum_and_elastic_energy_collision_by_collision(dim, r, beta):
    """In every collision of the pair (i, j), in exact rational arithmetic on the stored doubles:
    momentum changes only by the rounding of v1 - d and v2 + d, at most eps/2 (|v1'| + |v2'|)
    per component; for r = 1 with beta = -1 or 1 the pair's energy changes by at most
    32 eps times its energy (a generous bound of the rounding of the rule's ~20 operations),
    and the total energy over the whole run by the sum of those bounds.  For r < 1 the pair's
    energy falls."""
    from fractions import Fraction as F
    N = 40
    e = started(scene(dim=dim, N=N, r=r, beta=beta, equilibration=1.0))
    I = F(moment_of_inertia(e.scene.q))
    elastic = r == 1.0 and abs(beta) == 1.0

    def pair(sn, i, j):
        v = [[F(x) for x in sn.velocities[k]] for k in (i, j)]
        E = sum(x * x for x in v[0] + v[1]) / 2
        if sn.spins is not None:
            E += I * sum(F(x) ** 2 for k in (i, j) for x in sn.spins[k]) / 2
        return v, E

    def total(sn):
        E = sum(F(x) ** 2 for x in sn.velocities.ravel()) / 2
        if sn.spins is not None:
            E += I * sum(F(x) ** 2 for x in sn.spins.ravel()) / 2
        return E

    E_start, budget = total(e.snapshot()), F(0)
    for k in range(1, 801):
        i, j = (int(x) for x in e.state.ints[3:5])
        (v1, v2), E0 = pair(e.snapshot(), i, j)
        assert e.advance(math.inf, k) == 1
        (w1, w2), E1 = pair(e.snapshot(), i, j)
        bound = F(EPS) / 2 * (max(abs(x) for x in w1) + max(abs(x) for x in w2))
        for d in range(dim):
            assert abs(w1[d] + w2[d] - v1[d] - v2[d]) <= bound, (k, d)
        if elastic:
            assert abs(E1 - E0) <= 32 * F(EPS) * E0, (k, float(E1 - E0))
            budget += 32 * F(EPS) * E0
        else:
            assert E1 <= E0 * (1 + 32 * F(EPS)), k
    if elastic:
        assert abs(total(e.snapshot()) - E_start) <= budget


# ------------------------------------------------------------------ exactness of the thinning --
def test_each_ordered_pair_is_next_with_probability_proportional_to_its_relative_speed():
    """The majorant and its acceptance make the process exact: in a tiny gas whose speeds span
    a factor 50 (so the speed bounds differ much), repeated draws of the next collision of one
    fixed state give each ordered pair (i, j) with probability |g_ij| / sum |g| (chi-square over
    the N (N - 1) pairs at 5 sigma) and an exponential waiting time of mean 1 / R,
    R = lam0 sum_(i != j) |g_ij| / (N (N - 1)) (the docstring's pair rate; 5 sigma)."""
    N, M = 5, 100_000
    e = DSMCEngine(scene(dim=3, N=N, r=1.0, beta=-1.0))
    vel = np.array([[0.05, 0.0, 0.0], [1.0, -0.3, 0.2], [-0.4, 0.9, 0.1], [0.2, 0.1, -2.5],
                    [-0.85, -0.7, 2.2]])
    e.start_from(e.placeholder_positions(), vel - vel.mean(axis=0))
    v = e.snapshot().velocities
    g = np.linalg.norm(v[:, None, :] - v[None, :, :], axis=2)
    s = e.state
    counts = np.zeros((N, N), np.int64)
    waits = np.empty(M)
    for m in range(M):
        e._schedule()   # the next accepted candidate after reals[TIME]; the state is unchanged
        counts[s.ints[3], s.ints[4]] += 1
        waits[m] = s.reals[1] - s.reals[0]
    assert np.all(np.diag(counts) == 0)
    off = ~np.eye(N, dtype=bool)
    expected = M * g[off] / g[off].sum()
    chi2 = np.sum((counts[off] - expected) ** 2 / expected)
    dof = N * (N - 1) - 1
    assert abs(chi2 - dof) < 5 * math.sqrt(2 * dof), chi2
    R = e.lam0 * g[off].sum() / (N * (N - 1))
    assert abs(waits.mean() * R - 1.0) < 5 / math.sqrt(M), waits.mean() * R
    assert abs(np.var(waits) * R * R - 1.0) < 5 * math.sqrt(8 / M)   # exponential: var = mean^2


@pytest.mark.parametrize("dim,beta", [(3, 0.0), (2, -1.0)])
def test_speed_bounds_are_whole_quanta_their_sum_is_exact_and_smax_bounds_them(dim, beta):
    """Through a strong cooling (r = 0.4, 30000 collisions: the scale EXP moves by 41 binades
    in 3D and 62 in 2D, with one and two drift boosts), every stored bound is a whole number of
    quanta and at least |v_i - V|, ints[SSUM] is their exact sum and SMAX at least each of
    them, checked every 150 collisions; the rate is then a positive finite number."""
    N = 300
    e = started(scene(dim=dim, N=N, r=0.4, beta=beta))
    s = e.state
    exp0 = int(s.ints[2])
    for _ in range(200):
        e.advance(math.inf, e.collisions + 150)
        q = s.sp.astype(np.float64) / K.QUANTUM
        assert np.all(q == np.floor(q)), "a bound is not a whole number of quanta"
        assert int(s.ints[6]) == int(q.astype(np.int64).sum())
        assert s.reals[2] >= s.sp.max()
        V = s.reals[3:3 + dim]
        speed = np.sqrt(np.sum((s.v - V) ** 2, axis=1))
        assert np.all(s.sp.astype(np.float64) >= speed)
    assert int(s.ints[2]) < exp0 - 20 and int(s.ints[5]) >= 1, "no strong cooling, no boost"
    lam = e.candidate_rate()
    assert 0.0 < lam < math.inf


def test_bounds_max_is_the_largest_bound_exactly():
    """The majorant pass (the largest float32 bit pattern read as int32, converted back) gives
    the float32 maximum exactly: normal and subnormal numbers, zeros, infinity; NaN as NaN."""
    bmax = K.build(3, True).bounds_max
    rng = np.random.default_rng(5)
    for scale in (1.0, 2.0 ** -28, 2.0 ** -140, 2.0 ** 100):
        for n in (1, 7, 8, 9, 1000):
            sp = (rng.random(n) * scale).astype(np.float32)
            assert bmax(sp) == float(sp.max())
    assert bmax(np.zeros(5, np.float32)) == 0.0
    tiny = np.full(3, np.float32(1e-45))            # the smallest subnormal, 2^-149
    assert bmax(tiny) == 2.0 ** -149
    assert bmax(np.array([1.0, np.inf, 2.0], np.float32)) == math.inf
    assert bmax(np.array([np.float32(3.999999761581421)], np.float32)) == float(np.float32(3.999999761581421))
    assert math.isnan(bmax(np.array([1.0, np.nan, 2.0], np.float32)))


# ------------------------------------------------------------------ collision frequency --
@pytest.mark.parametrize("dim,rho", [(2, 0.01), (2, 0.25), (3, 0.0021), (3, 0.25)])
def test_collision_frequency_is_enskogs_for_elastic_smooth_gases(dim, rho):
    """2 n / (N t) = nu_E = G T^(1/2)/2 with T = 1 constant.  The collision times are the
    arrival times of a point process whose rate sum_pairs k c_D |g_ij| fluctuates by O(N^-1/2)
    about its mean and decorrelates within a collision per particle, so the relative standard
    error of the rate from n collisions is (1 + O(1)/N)/sqrt(n); the mean for the N-particle
    microcanonical distribution differs from the Maxwellian one by O(1/N).  Tolerance:
    5/sqrt(n) + 2/N."""
    N, n = 4000, 2_000_000
    e = started(scene(dim=dim, N=N, rho=rho, r=1.0, beta=-1.0, equilibration=5.0))
    e.advance(math.inf, n)
    rate = 2.0 * e.collisions / (N * e.time)
    nu = 0.5 * theory.time_scale(dim, rho)
    assert abs(rate / nu - 1.0) < 5.0 / math.sqrt(n) + 2.0 / N, rate / nu
    T = np.sum(e.snapshot().velocities ** 2) / (N * dim)
    assert abs(T - 1.0) < 1e-10


# ------------------------------------------------------------------ reproducibility --
def test_same_seed_same_energies_other_seed_other_energies():
    sc = scene(dim=2, N=300, stop={"collisions_per_particle": 20.0, "temperature": 1e-300},
               observables=["kurtosis"])
    a = Runner(sc, engine="dsmc").run().energies_csv()
    b = Runner(sc, engine="dsmc").run().energies_csv()
    c = Runner(scene_from_dict({**sc.to_dict(), "seed": 2}), engine="dsmc").run().energies_csv()
    assert a == b and a != c
    assert len(a.splitlines()) > 10


def test_no_events_says_the_gas_cooled_beyond_float64_not_that_pairs_recede(monkeypatch):
    """DSMC returns NO_EVENTS only when the candidates' rate or the next collision's time leaves
    the float64 range (a gas cooled for hundreds of decades); its reason says so, in both
    cases, and the runner raises with that reason."""
    from roughgas.core.engine import Status
    e = DSMCEngine(scene(dim=3, N=50))
    e.start()
    s = e.state
    s.ints[2] = -1200            # speeds of order 2^-1200: Lambda underflows to 0
    e._schedule()
    assert e.advance(math.inf, e.collisions + 10) == Status.NO_EVENTS
    assert "Lambda = 0.0 is no longer a positive finite number" in e.no_events_reason()
    e = DSMCEngine(scene(dim=2, N=50))
    e.start()
    e.state.ints[2] = -1040      # Lambda of order 1e-310 > 0: the waiting time overflows
    e._schedule()
    assert e.advance(math.inf, e.collisions + 10) == Status.NO_EVENTS
    assert "time of the next collision overflowed" in e.no_events_reason()
    monkeypatch.setattr(DSMCEngine, "_advance", lambda self, t, n: int(Status.NO_EVENTS))
    with pytest.raises(RuntimeError, match="DSMC: no further collision can be timed"):
        Runner(scene(dim=2, N=50), engine="dsmc").run()


@pytest.mark.parametrize("dim,beta", [(2, 0.3), (3, 0.0), (3, -1.0)])
def test_a_state_restored_into_a_fresh_engine_continues_bit_for_bit(dim, beta):
    rng = np.random.default_rng(dim * 10 + int(beta))
    sc = scene(dim=dim, N=150, r=0.7, beta=beta)
    end = 20_000   # past several majorant refreshes and rescalings (r = 0.7 cools fast)
    a = started(sc)
    cut = int(rng.integers(1, end))
    a.advance(math.inf, cut)
    b = DSMCEngine(sc)
    b.restore(state_from_arrays(b.state, copy.deepcopy(state_to_arrays(a.state))))
    # go on in different chunkings, with a time boundary on the way
    t_mid = a.time * 1.5
    a.advance(t_mid, end)
    for k in range(cut, end, 997):
        b.advance(t_mid, k)
    b.advance(t_mid, end)
    assert a.time == b.time
    a.advance(math.inf, end)
    b.advance(math.inf, end)
    assert a.collisions == b.collisions == end and a.time == b.time
    sa, sb = state_to_arrays(a.state), state_to_arrays(b.state)
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
    assert a.exponent < -2   # the run went through exact rescalings
    for e in (a, b):         # the restored state is packed again (the layout of the loop)
        assert_packed(e)


def test_times_power_of_two_is_ldexp_bit_for_bit():
    """The physical velocities of a sample: a product with 2^e where that is a normal number,
    np.ldexp beyond; the same bits either way, subnormal and overflowing results included."""
    from roughgas.core.observables import times_power_of_two
    rng = np.random.default_rng(3)
    a = rng.normal(size=(20000, 3)) * np.exp(rng.uniform(-700.0, 700.0, size=(20000, 3)))
    a[0, 0], a[1, 1], a[2, 2] = 5e-324, 2.2250738585072014e-308, 1.7e308
    view = np.zeros((20000, 8))[:, 2:5]
    view[:] = a
    with np.errstate(over="ignore", under="ignore"):
        for e in (-1100, -1074, -1022, -600, -3, 0, 5, 600, 1023, 1030):
            for x in (a, view):
                assert np.array_equal(times_power_of_two(x, e).view(np.int64),
                                      np.ldexp(x, e).view(np.int64)), e


def assert_packed(e):
    """v, w and count of each particle in one record, the records aligned to 64 bytes."""
    s = e.state
    rec = e._record
    assert rec.ctypes.data % 64 == 0 and rec.shape[1] * 8 in (32, 64)
    for a in ((s.v, s.w, s.count) if e.rotating else (s.v, s.count)):
        assert np.shares_memory(a, rec) and a.strides[0] == rec.strides[0]
    assert s.count.dtype == np.int64 and s.v.ctypes.data == rec.ctypes.data


def test_runner_interrupted_and_resumed_writes_the_same_energies(tmp_path, monkeypatch):
    sc = scene(dim=3, N=200, stop={"collisions_per_particle": 40.0, "temperature": 1e-300},
               observables=["kurtosis"])
    whole = Runner(sc, engine="dsmc").run()
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "1700")
    with pytest.raises(Interrupted):
        Runner(sc, tmp_path, checkpoint_every=3.3, engine="dsmc").run()
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    ck = load_checkpoint(tmp_path)
    assert ck["engine"] == "dsmc"
    resumed = Runner(ck["scene"], tmp_path, checkpoint_every=3.3, engine="dsmc").run(ck)
    assert resumed.energies_csv() == whole.energies_csv()


def test_cli_run_writes_the_columns(tmp_path):
    out = tmp_path / "o"
    rc = main(["run", "--engine", "dsmc", "--quiet", "--out", str(out), "--set", "particles=500",
               "--set", "stop.temperature=0.1", "--set", "equilibration=2",
               "--set", 'observables=["kurtosis"]'])
    assert rc == 0
    head = (out / "energies.csv").read_text().splitlines()[0]
    assert head.split(",")[-1] == "kurtosis"


# ------------------------------------------------------------------ the Gaussian theory --
def test_smooth_elastic_gas_stays_maxwellian():
    """r = 1, beta = -1: the Gaussian theory is exact, T stays 1 (to round-off), R = 0, and
    a20 of an equilibrium gas is 0 within its standard error: for a Maxwellian in D dimensions
    the estimator from N independent velocities has variance 8/(D(D+2)) / N to leading order
    (the delta method on <v^4>/<v^2>^2); 5 sigma on each of M snapshots."""
    N, D = 4000, 3
    e = started(scene(dim=D, N=N, r=1.0, beta=-1.0, equilibration=5.0))
    sd = math.sqrt(8.0 / (D * (D + 2)) / N)
    for k in range(1, 11):
        e.advance(math.inf, k * 5 * N)
        s = e.snapshot()
        assert abs(np.sum(s.velocities ** 2) / (N * D) - 1.0) < 1e-11
        assert s.spins is None
        assert abs(a20(s)) < 5 * sd


def hcs_a20(D, r, N, per_particle, skip, seeds=(1,)):
    """The time average of a20 in the homogeneous cooling state of a smooth gas, and its
    standard error from batch means (snapshots every 2 collisions per particle, batches of 10
    snapshots, far longer than the relaxation time of a20 of about 1-2 collisions per
    particle), over the runs of the given seeds (their batches pooled)."""
    batches = []
    for seed in seeds:
        e = started(scene(dim=D, N=N, r=r, beta=-1.0, equilibration=2.0, seed=seed))
        vals = []
        k = 0
        while k < per_particle:
            k += 2
            e.advance(math.inf, k * N // 2)
            if k > skip:
                # the engine's stored velocities, 2^-EXP times the physical ones: the same
                # a20, and no underflow where the gas has cooled beyond float64 (r <= 0.7
                # after 2000 collisions per particle: the physical velocities are then 0)
                vals.append(a20_of(e.state.v))
        vals = np.array(vals)
        batches.append(vals[: len(vals) // 10 * 10].reshape(-1, 10).mean(axis=1))
    batches = np.concatenate(batches)
    return batches.mean(), batches.std(ddof=1) / math.sqrt(len(batches))


# The accuracy of van Noije & Ernst's first Sonine a2 (Granular Matter 1, 57 (1998)) against
# DSMC of the Enskog-Boltzmann equation.  The literature reachable here states it in words
# only (abstracts; the tables of Santos & Montanero, Granular Matter 11, 157 (2009),
# arXiv:0812.3022, were not reachable): Brilliantov & Poeschel, EPL 74, 424 (2006)
# (cond-mat/0511483), the third Sonine coefficient a3 "is of the same order of magnitude as the
# second Sonine coefficient a2".  So the accuracy is derived here instead, by the next orders:
# verification/sonine_smooth.py gives a2 of the Sonine densities of 1 to 4 terms exactly from
# the project's collision rule (its first order is van Noije & Ernst's closed form to 1e-12).
# The error of order n is estimated by |a2(4) - a2(n)|, that of the fourth by its last
# correction |a2(4) - a2(3)| (the third order's |a2(3) - a2(2)| understates the second order's
# error by up to 2.0 times in 2D for r >= 0.7: DSMC said so).  At r = 0.9 van Noije & Ernst's
# a2 is off by 10.7 % (2D) and 7.8 % (3D) of a2(4).
# Measured (N = 20000, 2000 collisions per particle, 2026-12-22; one run for r >= 0.6, four
# pooled for r = 0.5 and 0.4), DSMC - second, third and fourth order, in standard errors:
#   2D r = 0.9: -2.3, -1.1, -1.0; 0.8: -3.3, -1.3, -0.9; 0.7: -0.0, +1.1, +2.1; 0.6: +4.7, -2.4, +2.4
#   3D r = 0.9: -0.2, +0.4, +0.4; 0.8: -2.1, -1.0, -0.9; 0.7: -2.1, -1.5, -1.1; 0.6: +2.2, -0.6, +1.0
# DSMC - first order is 12-16 standard errors in 2D, 5-11 in 3D at r = 0.9 to 0.6.  Below, the
# orders alternate without settling (2D r = 0.4: a2 = 0.093, 0.126, 0.094 at orders 2, 3, 4):
# at r = 0.5 (0.4) DSMC is +38 (+82) se above the second order and -20 (-61) se below the
# third in 2D, +18 (+44) and -7.7 (-21) se in 3D (of four runs; one run is only about 4 se
# from the third order in 3D at r = 0.5), so the two bracket it (test_validation_a20_bracketed).
def sonine_accuracy(D, r):
    """(a2 of orders 1, 2, 3, 4, and the estimated errors |a2(4) - a2(n)| of orders 1, 2, 3 and
    |a2(4) - a2(3)| of the fourth) of the smooth cooling state."""
    orders = (van_noije_ernst_a2(D, r),) + tuple(smooth_hcs(D, r, order=k)[0] for k in (2, 3, 4))
    best = orders[3]
    errors = tuple(abs(best - x) for x in orders[:3]) + (abs(best - orders[2]),)
    return orders, errors


def check_a20_against_sonine(D, r, mean, se):
    orders, errors = sonine_accuracy(D, r)
    print(f"D={D} r={r}: DSMC a20 = {mean:.5f} +- {se:.5f}; Sonine orders 1-4 "
          + ", ".join(f"{x:.5f} (error {e:.5f})" for x, e in zip(orders, errors)))
    # the fourth order, where the series has settled, within its last correction
    assert abs(mean - orders[3]) < math.hypot(errors[3], 4 * se), (mean, se, orders[3], errors[3])
    # van Noije & Ernst's value within its estimated error (the check: it follows from
    # the assertion above by the triangle inequality, and is stated for the record; that DSMC
    # resolves this error at all is test_validation_a20_precise's last assertion)
    assert abs(mean - orders[0]) < errors[0] + math.hypot(errors[3], 4 * se), (mean, se, orders[0])


@pytest.mark.parametrize("D", [2, 3])
def test_late_time_a20_of_smooth_inelastic_gas_is_van_noije_ernsts_a2(D):
    """Within the accuracy of the first Sonine approximation, derived from the second one, at
    r = 0.9.  N = 20000 to 1000 collisions per particle (about 2 s): the standard error must be
    small enough that 4 se is below the first order's error delta1 in 2D (so that van Noije &
    Ernst's value and the second order are told apart there; in 3D delta1 is 0.0011, about
    3 se: the validation runs, twice as long, resolve it)."""
    r = 0.9
    mean, se = hcs_a20(D, r, N=20000, per_particle=1000, skip=20)
    check_a20_against_sonine(D, r, mean, se)
    delta1 = sonine_accuracy(D, r)[1][0]   # van Noije & Ernst's error
    assert 4 * se < (delta1 if D == 2 else 2 * delta1), (se, delta1)


# ------------------------------------------------------------------ validation (long) --
@pytest.mark.validation
@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("r", [0.9, 0.8, 0.7, 0.6])
def test_validation_a20_precise(D, r):
    mean, se = hcs_a20(D, r, N=20000, per_particle=2000, skip=20)
    check_a20_against_sonine(D, r, mean, se)
    # and DSMC resolves van Noije & Ernst's error: the check above is not vacuous
    (first, *_), _ = sonine_accuracy(D, r)
    assert abs(mean - first) > 4 * se, (mean, se, first)


@pytest.mark.validation
@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("r", [0.5, 0.4])
def test_validation_a20_bracketed(D, r):
    """Strong dissipation: the Sonine orders alternate, and DSMC's a20 lies between the second
    and the third order, more than 4 standard errors from each: the truncation error of either
    is then at most |a2(3) - a2(2)| (8 to 29 % of a2 at r = 0.5 and 0.4).  Four runs: in 3D at
    r = 0.5 the third order is only about 4 standard errors of one run above DSMC's a20
    (0.0012: eight runs of 2000 collisions per particle, seeds 1 to 4 with this loop and with
    the single-majorant loop before it, gave 0.04746 on average, spread 0.00035), so one run
    passes or fails by chance; four runs put it about 8 standard errors away."""
    mean, se = hcs_a20(D, r, N=20000, per_particle=2000, skip=20, seeds=(1, 2, 3, 4))
    (_, second, third, _), _ = sonine_accuracy(D, r)
    print(f"D={D} r={r}: DSMC a20 = {mean:.5f} +- {se:.5f}; second {second:.5f}, third {third:.5f}")
    lo, hi = sorted((second, third))
    assert lo + 4 * se < mean < hi - 4 * se, (mean, se, second, third)


@pytest.mark.validation
@pytest.mark.parametrize("D,beta", [(2, 0.0), (3, 0.0), (2, 0.5), (3, -0.5)])
def test_validation_rough_T_R_against_the_gaussian_theory(D, beta):
    """DSMC T(tau), R(tau) of rough particles against Eqs. (15)/(21): the deviation is the
    non-Gaussian part (molecular chaos is exact here).  Measured (N = 20000, one seed, to 300
    collisions per particle, tau > 0.1): max |T/T_th - 1| 1.2-1.7 %, max |R/R_th - 1| 5-12 %
    (largest early, -3.5 to -4.5 % at the end).  No theory bounds it; this is a regression
    bound at about 1.5 times the measured values, not a physical tolerance."""
    N, r = 20000, 0.9
    sc = scene(dim=D, N=N, r=r, beta=beta, equilibration=2.0,
               stop={"collisions_per_particle": 300.0, "temperature": 1e-300},
               sampling={"first": 0.01, "per_decade": 5})
    df = Runner(sc, engine="dsmc").run().samples
    df = df[df.tau > 0.1]
    th = theory.solve(D, r, beta, df.tau.to_numpy(), solver="exact", q=sc.q)
    dT = df["T"].to_numpy() / th["T"].to_numpy() - 1
    dR = df["R"].to_numpy() / th["R"].to_numpy() - 1
    print(f"D={D} beta={beta}: max |T/T_th - 1| = {np.max(np.abs(dT)):.4f}, "
          f"max |R/R_th - 1| = {np.max(np.abs(dR)):.4f}, at the end {dT[-1]:.4f}, {dR[-1]:.4f}")
    assert np.max(np.abs(dT)) < 0.03 and np.max(np.abs(dR)) < 0.18
