"""Whole runs of the reference engine: geometry, conservation laws, time reversal, Enskog."""
import math

import numpy as np
import pytest

from roughgas import theory
from roughgas.core.observables import temperatures
from roughgas.reference import ReferenceEngine
from roughgas.runner import run as _run


def run(sc):
    return _run(sc, engine="reference")
from roughgas.core.scene import scene_from_dict


def scene(**kw):
    base = dict(dimension=2, particles=64, volume_fraction=0.25, restitution=1.0,
                tangential_restitution=-1.0, equilibration=5)
    base.update(kw)
    return scene_from_dict(base)


def min_pair_distance(engine):
    x = engine.positions()
    L = engine.L
    d = x[:, None, :] - x[None, :, :]
    d -= L * np.floor(d / L + 0.5)
    r = np.sqrt(np.sum(d * d, axis=-1))
    np.fill_diagonal(r, np.inf)
    return r.min()


def total_energy(engine):
    s = engine.state
    E = 0.5 * np.sum(s.vel ** 2)
    if s.spin is not None:
        E += 0.5 * engine.I * np.sum(s.spin ** 2)
    return E


@pytest.mark.parametrize("dim,r,beta", [(2, 0.8, 0.4), (3, 0.7, -0.3), (2, 0.3, 1.0)])
def test_no_overlap_and_zero_momentum(dim, r, beta):
    e = ReferenceEngine(scene(dimension=dim, restitution=r, tangential_restitution=beta,
                              volume_fraction=0.3 if dim == 2 else 0.2))
    e.start()
    vscale = math.sqrt(np.mean(e.state.vel ** 2))
    n = 0
    while n < 3000:
        if e.step():
            n += 1
            if n % 50 == 0:
                assert min_pair_distance(e) >= 1.0 - 1e-10
    P = np.sum(e.state.vel, axis=0)
    assert np.all(np.abs(P) <= 1e-13 * e.N * vscale)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [-1.0, 1.0])
def test_elastic_runs_conserve_energy(dim, beta):
    e = ReferenceEngine(scene(dimension=dim, tangential_restitution=beta,
                              volume_fraction=0.25 if dim == 2 else 0.15))
    e.start()
    E0 = total_energy(e)
    n = 0
    while n < 10_000:
        n += e.step()
    assert abs(total_energy(e) / E0 - 1) <= 1e-11
    # E = (D/2) T + ((2D - 3)/2) R per particle, in the run's own observables
    T, R = temperatures(e.snapshot(), e.scene)
    assert abs((dim / 2 * T + (2 * dim - 3) / 2 * R) / (dim / 2) - 1) <= 1e-11


def test_time_reversal_returns_the_initial_positions():
    e = ReferenceEngine(scene(particles=400, volume_fraction=0.25))
    e.start()
    x0 = e.positions(0.0)
    n = 0
    while n < 1000:
        n += e.step()
    t_f = e.state.time
    e.reverse()
    n = 0
    while n < 1000:
        n += e.step()
    x_back = e.positions(2 * t_f)
    d = x_back - x0
    d -= e.L * np.floor(d / e.L + 0.5)
    assert np.max(np.abs(d)) <= 1e-8


@pytest.mark.parametrize("dim,N", [(2, 400), (3, 400)])
def test_elastic_collision_rate_is_enskogs(dim, N):
    """nu = 2 (pair collisions) / (N t) against nu_E = G T^(1/2) / 2 with g(2a) of Eq. (23) or
    (24), at volume fraction 0.1; standard error from 10 batches of the run, bound 4 SE."""
    sc = scene(dimension=dim, particles=N, volume_fraction=0.1, equilibration=10)
    e = ReferenceEngine(sc)
    e.start()
    rates, t_last = [], 0.0
    per_batch = 2000
    for _ in range(10):
        n = 0
        while n < per_batch:
            n += e.step()
        rates.append(2 * per_batch / (N * (e.state.time - t_last)))
        t_last = e.state.time
    rates = np.array(rates)
    nu = rates.mean()
    se = rates.std(ddof=1) / math.sqrt(len(rates))
    nu_E = theory.time_scale(dim, 0.1) / 2
    assert abs(nu - nu_E) <= 4 * se, (nu, nu_E, se)
    assert se / nu < 0.02


def test_two_particles_in_a_small_box_conserve_energy():
    """N = 2: the pair meets again and again through the periodic images (re-predictions)."""
    tr = run(scene(particles=2, tangential_restitution=1.0, stop={"collisions_per_particle": 200}))
    E = tr.samples["T"] + tr.samples["R"] / 2
    assert np.max(np.abs(E - 1)) <= 1e-12
    assert tr.metadata["counters"]["repredictions"] > 0
    assert tr.metadata["stopped_by"] == "collisions_per_particle"


def test_same_seed_same_run_and_quench_at_unit_temperature():
    sc = scene(restitution=0.9, tangential_restitution=0.2, stop={"collisions_per_particle": 20})
    a, b = run(sc), run(sc)
    assert a.energies_csv() == b.energies_csv()
    first = a.samples.iloc[0]
    assert first["t"] == 0 and abs(first["T"] - 1) < 1e-15 and first["R"] == 0
    c = run(sc.replace(seed=2))
    assert c.energies_csv() != a.energies_csv()


def test_smooth_scene_has_no_spin_state():
    e = ReferenceEngine(scene(restitution=0.9, tangential_restitution=-1.0))
    e.start()
    assert e.state.spin is None and e.state.last_collision is None
    tr = run(scene(restitution=0.9, tangential_restitution=-1.0, stop={"collisions_per_particle": 5}))
    assert tr.metadata["effects"]["rotation"] is False
    assert (tr.samples["R"] == 0).all()


def test_contact_time_model_makes_recent_colliders_elastic():
    tr = run(scene(particles=64, volume_fraction=0.4, restitution=0.3, tangential_restitution=0.0,
                   contact_time=0.05, stop={"collisions_per_particle": 10}))
    assert tr.metadata["effects"]["contact_time_model"] is True
    assert tr.metadata["counters"]["elastic_by_contact_time"] > 0


@pytest.mark.parametrize("dim,beta", [(2, 0.0), (3, 0.5), (2, -0.7)])
def test_every_collision_loses_exactly_the_energy_of_the_rule(dim, beta):
    """The engine applies Eqs. (1)-(4) with the right normal and velocities: the energy change
    of each collision equals the exact formula of the pre-collision relative velocities."""
    from roughgas.core import physics
    e = ReferenceEngine(scene(dimension=dim, restitution=0.7, tangential_restitution=beta,
                              volume_fraction=0.25 if dim == 2 else 0.15))
    e.start()
    ledger = []
    original = e._collide

    def checked(s, i, j, t):
        r, b = e.scene.restitution, e.scene.tangential_restitution
        E0 = total_energy(e)
        xi = s.pos[i] + s.vel[i] * (t - s.clock[i])
        xj = s.pos[j] + s.vel[j] * (t - s.clock[j])
        d = xi - xj
        d -= e.L * np.floor(d / e.L + 0.5)
        n = d / np.linalg.norm(d)
        g = s.vel[i] - s.vel[j]
        gn = g @ n
        w = (s.spin[i] + s.spin[j]) * e.I / e.I
        vr = -0.5 * (w * np.array([-n[1], n[0]]) if dim == 2 else np.cross(w, n))
        gt = g - gn * n + vr
        original(s, i, j, t)
        dE = physics.collision_energy_change(gn * gn, gt @ gt, r, b, e.scene.q)
        ledger.append((total_energy(e) - E0 - dE) / E0)

    e._collide = checked
    n = 0
    while n < 2000:
        n += e.step()
    assert max(abs(x) for x in ledger) <= 1e-13
