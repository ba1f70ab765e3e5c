"""The collision rule, Eqs. (1)-(4), over random pre-collision states; the HCS constants
re-derived by Monte Carlo over it; the numpy mirrors of the kernels bit for bit."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughgas import theory
from roughgas.core import physics
from roughgas.reference import collide
from roughgas.verification.montecarlo import hcs_constants_mc

A = 0.5
comp = st.floats(-10.0, 10.0, allow_nan=False)


def vec(dim):
    return st.lists(comp, min_size=dim, max_size=dim).map(np.array)


@st.composite
def pre_collision(draw):
    dim = draw(st.sampled_from([2, 3]))
    n = draw(vec(dim))
    if np.linalg.norm(n) < 1e-3:
        n = np.eye(dim)[0]
    n = n / np.linalg.norm(n)
    v1, v2 = draw(vec(dim)), draw(vec(dim))
    if dim == 2:
        w1, w2 = draw(comp), draw(comp)
    else:
        w1, w2 = draw(vec(3)), draw(vec(3))
    r = draw(st.floats(0.0, 1.0))
    beta = draw(st.floats(-1.0, 1.0))
    q = draw(st.floats(0.05, 1.0))
    return dim, n, v1, v2, w1, w2, r, beta, q


def cross(a, b):
    """a x b with a scalar z-spin in 2D: (w z) x n and n x g."""
    if np.ndim(a) == 0:       # scalar spin times z, crossed with an in-plane vector
        return a * np.array([-b[1], b[0]])
    if len(a) == 2 and np.ndim(b) == 1 and len(b) == 2:
        return a[0] * b[1] - a[1] * b[0]
    return np.cross(a, b)


def contact_velocities(n, v1, v2, w1, w2):
    g = v1 - v2
    gn = float(g @ n)
    vt = g - gn * n
    vr = -A * cross(np.asarray(w1) + np.asarray(w2), n)
    return gn, vt + vr


def kinetic(v1, v2, w1, w2, q):
    I = q * A * A
    return 0.5 * (v1 @ v1 + v2 @ v2) + 0.5 * I * (np.sum(np.square(w1)) + np.sum(np.square(w2)))


@settings(max_examples=300)
@given(pre_collision())
def test_collision_rule_properties(case):
    dim, n, v1, v2, w1, w2, r, beta, q = case
    a1, a2, b1, b2 = collide(n, v1, v2, w1, w2, r, beta, q, A)
    scale = 1.0 + np.abs(v1).max() + np.abs(v2).max() + A * (np.abs(w1).max() + np.abs(w2).max())
    eps = 1e-13 * scale
    # total momentum
    assert np.allclose(a1 + a2, v1 + v2, rtol=0, atol=eps)
    # angular momentum of each particle about the contact point P, I w + (r_cm - P) x v, with
    # r_1 - P = +a n and r_2 - P = -a n
    I = q * A * A
    L1 = lambda v, w: I * np.asarray(w) + cross(A * n, v)
    L2 = lambda v, w: I * np.asarray(w) + cross(-A * n, v)
    assert np.allclose(L1(a1, b1), L1(v1, w1), rtol=0, atol=eps)
    assert np.allclose(L2(a2, b2), L2(v2, w2), rtol=0, atol=eps)
    # normal and contact-point tangential relative velocities
    gn, gt = contact_velocities(n, v1, v2, w1, w2)
    gn2, gt2 = contact_velocities(n, a1, a2, b1, b2)
    assert abs(gn2 + r * gn) <= eps
    assert np.allclose(gt2, -beta * gt, rtol=0, atol=eps)
    # energy: the exact per-collision formula, to round-off of the pair's kinetic energy
    E0, E1 = kinetic(v1, v2, w1, w2, q), kinetic(a1, a2, b1, b2, q)
    dE = physics.collision_energy_change(gn * gn, float(gt @ gt), r, beta, q)
    assert abs((E1 - E0) - dE) <= 1e-13 * (E0 + 1.0)
    assert dE <= 0.0


@settings(max_examples=100)
@given(pre_collision(), st.sampled_from([-1.0, 1.0]))
def test_elastic_limits_conserve_energy(case, beta):
    dim, n, v1, v2, w1, w2, _, _, q = case
    a1, a2, b1, b2 = collide(n, v1, v2, w1, w2, 1.0, beta, q, A)
    E0, E1 = kinetic(v1, v2, w1, w2, q), kinetic(a1, a2, b1, b2, q)
    assert abs(E1 - E0) <= 1e-13 * (E0 + 1.0)


@given(pre_collision())
def test_smooth_kernels_equal_rough_kernels_at_beta_minus_one(case):
    """The spin-free kernels the engines use for beta = -1 give the same velocities."""
    dim, n, v1, v2, w1, w2, r, _, q = case
    a1, a2, _, _ = collide(n, v1, v2, w1, w2, r, -1.0, q, A)
    cn = 0.5 * (1 + r)
    if dim == 2:
        out = physics.collide_smooth_2d(*n, *v1, *v2, cn)
    else:
        out = physics.collide_smooth_3d(*n, *v1, *v2, cn)
    assert np.array_equal(np.array(out), np.concatenate([a1, a2]))


@pytest.mark.parametrize("dim,r,beta", [(2, 0.9, 0.3), (2, 0.5, -0.9), (2, 1.0, 1.0),
                                        (3, 0.6, -0.5), (3, 0.99, 0.9), (3, 0.2, 0.0)])
def test_hcs_constants_by_monte_carlo_over_the_collision_rule(dim, r, beta):
    """A, B, C of Eqs. (14)/(20) within 4.5 standard errors of a seeded Monte Carlo over
    collide() with 4e5 flux-weighted pairs (false-alarm rate per constant ~ 1e-5)."""
    q = theory.default_inertia(dim)
    mc = hcs_constants_mc(dim, r, beta, q, samples=400_000, seed=12345)
    c = theory.constants(dim, r, beta, q)
    for name, (est, se) in mc.items():
        exact = getattr(c, name[0])
        assert abs(est - exact) <= 4.5 * se + 1e-15, (name, est, exact, se)


@settings(max_examples=50)
@given(st.sampled_from([2, 3]), st.integers(0, 2 ** 32 - 1))
def test_numpy_mirror_of_contact_time_is_bitwise_the_scalar_kernel(dim, seed):
    rng = np.random.default_rng(seed)
    N = 64
    pos = rng.uniform(0, 4, (N, dim))
    vel = rng.standard_normal((N, dim)) * 10.0 ** rng.uniform(-6, 2)
    clock = rng.uniform(0, 3, N)
    L = 4.0
    skip = rng.random(N) < 0.2
    shift = physics.image_shifts(pos[0] - pos, L)
    tv, _ = physics.contact_times(pos[0], vel[0], np.full(N, clock[0]), pos, vel, clock, shift, skip)
    for j in range(1, N):
        if dim == 2:
            ts = physics.contact_time_2d(*pos[0], *vel[0], clock[0], *pos[j], *vel[j], clock[j],
                                         *shift[j], bool(skip[j]))
        else:
            ts = physics.contact_time_3d(*pos[0], *vel[0], clock[0], *pos[j], *vel[j], clock[j],
                                         *shift[j], bool(skip[j]))
        assert ts == tv[j] or (math.isinf(ts) and math.isinf(tv[j]))
        for d in range(dim):
            assert physics.image_shift(pos[0, d] - pos[j, d], L) == shift[j, d]


def test_contact_time_solves_the_contact_condition():
    # head-on: separation 3, closing speed 2 -> touch after 1
    t = physics.contact_time_2d(0.0, 0.0, 1.0, 0.0, 0.0, 3.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, False)
    assert t == 1.0
    # receding or missing pairs never touch
    assert math.isinf(physics.contact_time_2d(0, 0, -1, 0, 0, 3, 0, 1, 0, 0, 0, 0, False))
    assert math.isinf(physics.contact_time_2d(0, 0, 1, 0, 0, 3, 2, 1, 0, 0, 0, 0, False))
