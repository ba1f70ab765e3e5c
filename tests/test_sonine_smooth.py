"""The second and third Sonine approximations of smooth inelastic particles
(verification/sonine_smooth.py): the first order is van Noije & Ernst's closed form, the
polynomials are orthogonal, the moments and the cooling rate are the known ones, the linear
theory needs only the linear part of the weight, and the elastic gas is Maxwellian.  Against
DSMC: tests/test_dsmc.py."""
import math

import numpy as np
import pytest
import sympy as sp

from roughgas.core import physics
from roughgas.verification.sonine_smooth import (collisional_moments, smooth_hcs, sonine_polynomial,
                                                 van_noije_ernst_a2)

cn, a2, a3, a4 = sp.symbols("cn a2 a3 a4")


@pytest.mark.parametrize("D", [2, 3])
def test_sonine_polynomials_are_s2_s3_and_orthogonal(D):
    """The general S_k is the module docstring's S2 and S3, and S_0 .. S_4 are orthogonal
    under the weight x^al e^-x of c^2 = x (al = D/2 - 1), which makes a_k the k-th cumulant."""
    x = sp.Symbol("x", positive=True)
    al = sp.Rational(D, 2) - 1
    S = [sp.expand(sonine_polynomial(k, al, x)) for k in range(5)]
    assert sp.expand(S[2] - ((al + 1) * (al + 2) / 2 - (al + 2) * x + x ** 2 / 2)) == 0
    assert sp.expand(S[3] - ((al + 1) * (al + 2) * (al + 3) / 6 - (al + 2) * (al + 3) * x / 2
                             + (al + 3) * x ** 2 / 2 - x ** 3 / 6)) == 0
    for j in range(5):
        for k in range(j + 1):
            ip = sp.integrate(S[j] * S[k] * x ** al * sp.exp(-x), (x, 0, sp.oo))
            if j == k:
                assert ip == sp.gamma(al + k + 1) / sp.factorial(k)
            else:
                assert ip == 0


@pytest.mark.parametrize("D", [2, 3])
@pytest.mark.parametrize("r", [0.99, 0.9, 0.8, 0.6, 0.5, 0.3])
def test_first_order_is_van_noije_and_ernsts_closed_form(D, r):
    got, a3v = smooth_hcs(D, r, order=1)
    assert a3v == 0.0
    assert got == pytest.approx(van_noije_ernst_a2(D, r), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("D", [2, 3])
def test_moments_and_cooling_rate_of_the_two_term_sonine_density(D):
    lam, mom = collisional_moments(D)
    assert sp.expand(mom[2] - D) == 0
    assert sp.expand(mom[4] - D * (D + 2) * (1 + a2)) == 0
    assert sp.expand(mom[6] - D * (D + 2) * (D + 4) * (1 + 3 * a2 - a3)) == 0
    # the energy loss: proportional to 1 - r^2 = -4 cn (cn - 1), and van Noije & Ernst's
    # first correction of the cooling rate, 1 + 3 a2 / 16, in any dimension
    base = sp.factor(lam[2].subs({a2: 0, a3: 0}))
    assert sp.simplify(base / (cn * (cn - 1))).is_number
    ratio = sp.Poly(sp.expand(sp.cancel(lam[2] / base)), a2, a3)
    assert ratio.coeff_monomial(1) == 1
    assert ratio.coeff_monomial(a2) == sp.Rational(3, 16)


@pytest.mark.parametrize("D", [2, 3])
def test_moments_of_the_three_term_density(D):
    lam, mom = collisional_moments(D, 3, True)
    assert sorted(lam) == sorted(mom) == [2, 4, 6, 8]
    assert sp.expand(mom[6] - D * (D + 2) * (D + 4) * (1 + 3 * a2 - a3)) == 0
    assert sp.expand(mom[8] - D * (D + 2) * (D + 4) * (D + 6) * (1 + 6 * a2 - 4 * a3 + a4)) == 0


@pytest.mark.parametrize("D", [2, 3])
def test_cooling_rate_coefficients_of_every_cumulant(D):
    """The energy loss Lambda_2 is proportional to <|g|^3> of the pair.  To first order, one
    particle's a_p S_p(c^2) gives the relative velocity the weight 2^-p a_p S_p(g^2/4)
    (convolution of a Laguerre term with a Gaussian), and <x^s S_p(x)> = (-1)^p binom(s, p) under
    the Gamma(D/2) weight (s = 3/2 here), so Lambda_2(a) / Lambda_2(0) = 1 + sum_p 2 (-1)^p
    binom(3/2, p) 2^-p a_p: 3/16, 1/64, 3/1024 and 3/4096 for p = 2 .. 5 in any dimension (3/16 is
    van Noije & Ernst's).  An independent closed form for the a3 and a4 terms that the Monte Carlo
    below resolves only coarsely."""
    a5 = sp.Symbol("a5")
    lam, mom = collisional_moments(D, 4, True)
    base = lam[2].subs({a2: 0, a3: 0, a4: 0, a5: 0})
    ratio = sp.Poly(sp.expand(sp.cancel(lam[2] / base)), a2, a3, a4, a5)
    for p, a in ((2, a2), (3, a3), (4, a4), (5, a5)):
        want = 2 * (-1) ** p * sp.binomial(sp.Rational(3, 2), p) / 2 ** p
        assert ratio.coeff_monomial(a) == want
    assert want == sp.Rational(3, 4096)
    # and the tenth moment of the four-term density
    assert sp.expand(mom[10] - D * (D + 2) * (D + 4) * (D + 6) * (D + 8)
                     * (1 + 10 * a2 - 10 * a3 + 5 * a4 - a5)) == 0


@pytest.mark.parametrize("D,order", [(2, 2), (3, 2), (2, 3)])
def test_the_linear_weight_changes_only_the_products_of_cumulants(D, order):
    """collisional_moments(linear=True) drops the product W(1) W(2) of the two particles'
    weights: its moments are those of the full weight up to terms of second order in the a's."""
    full, _ = collisional_moments(D, order, False)
    lin, _ = collisional_moments(D, order, True)
    a = sp.symbols([f"a{k}" for k in range(2, order + 2)])
    for k in full:
        P = sp.Poly(sp.expand(full[k] - lin[k]), *a)
        assert P.is_zero or min(sum(m) for m in P.monoms()) == 2, k


@pytest.mark.parametrize("D", [2, 3])
def test_elastic_gas_is_maxwellian_at_every_order(D):
    for order in (1, 2, 3, 4):
        for linear in ((True, False) if order < 3 or (D == 2 and order == 3) else (True,)):
            x = smooth_hcs(D, 1.0, order=order, linear=linear)
            assert len(x) == max(2, order)
            assert all(abs(y) < 1e-15 for y in x)


@pytest.mark.parametrize("D", [2, 3])
def test_each_order_corrects_less_than_the_one_before_near_elastic(D):
    """r = 0.99 and 0.9: |a2(n+1) - a2(n)| < |a2(n) - a2(n-1)| / 4 (n = 2, 3), and the third order keeps the
    second order's a3 to 15 %: the series converges there (tests/test_dsmc.py: at r <= 0.6 it
    alternates)."""
    for r in (0.99, 0.9):
        o1 = smooth_hcs(D, r, order=1)[0]
        o2, b2 = smooth_hcs(D, r, order=2)
        o3, b3, c3 = smooth_hcs(D, r, order=3)
        o4 = smooth_hcs(D, r, order=4)[0]
        assert abs(o3 - o2) < abs(o2 - o1) / 4
        assert abs(o4 - o3) < abs(o3 - o2) / 4
        assert abs(b3 - b2) < 0.15 * abs(b2)
        assert abs(c3) < abs(b3)


@pytest.mark.parametrize("D", [2, 3])
def test_second_order_corrections_are_small_near_elastic_and_same_sign_as_a2(D):
    """a3 is of the order of a2 (Brilliantov & Poeschel, EPL 74, 424 (2006)), and the products of
    cumulants (linear=False) change a2 at second order only."""
    for r in (0.99, 0.9):
        first = smooth_hcs(D, r, order=1)[0]
        lin, a3l = smooth_hcs(D, r, order=2)
        non, a3n = smooth_hcs(D, r, order=2, linear=False)
        assert a3l * lin > 0 and 0.1 < a3l / lin < 0.5
        assert abs(lin - first) < 0.15 * abs(first)
        assert abs(non - lin) < 0.01 * abs(lin)


@pytest.mark.parametrize("args", [(4, 0.9), (2, 1.5), (3, -0.1), (3, float("nan"))])
def test_bad_arguments_are_refused(args):
    with pytest.raises(ValueError):
        smooth_hcs(*args)
    for order in (0, 5):
        with pytest.raises(ValueError):
            smooth_hcs(2, 0.9, order=order)


@pytest.mark.parametrize("D", [2, 3])
def test_collisional_moments_against_monte_carlo_of_the_collision_rule(D):
    """Independent route: sqrt(pi) E[|g_x| Theta(-g_x) (psi(v1') + psi(v2') - psi(v1) - psi(v2))
    (S_k(c1^2) + S_k(c2^2))] over two unit Maxwellians, the rule applied by
    roughgas.core.physics to numpy arrays, against the sympy coefficient of a_k (k = 0: the
    Gaussian part) of every Lambda_2p, p = 1 .. 4, at r = 0.8; within 5 standard errors of
    4 10^6 pairs.  The standard errors are 0.2-5 % for the Gaussian and a2 coefficients, 15 % to
    more than the value for those of a3 and a4 in the higher moments (their weights are
    polynomials of degree 6 and 8 in c^2)."""
    r = 0.8
    lam, _ = collisional_moments(D, 3, True)
    cnv = (1 + r) / 2
    al = D / 2 - 1
    rng = np.random.default_rng(20261221 + D)
    sums = {}
    n_total = 0
    for _ in range(8):
        n = 500_000
        v1 = rng.standard_normal((D, n))
        v2 = rng.standard_normal((D, n))
        if D == 2:
            out = physics.collide_smooth_2d(1.0, 0.0, v1[0], v1[1], v2[0], v2[1], cnv)
        else:
            out = physics.collide_smooth_3d(1.0, 0.0, 0.0, *v1, *v2, cnv)
        v1p, v2p = np.array(out[:D]), np.array(out[D:])
        gx = v1[0] - v2[0]
        flux = np.where(gx < 0, -gx, 0.0) * math.sqrt(math.pi)
        e1, e2 = (v1 ** 2).sum(0), (v2 ** 2).sum(0)
        e1p, e2p = (v1p ** 2).sum(0), (v2p ** 2).sum(0)
        for k in (0, 2, 3, 4):
            wk = 1.0 if k == 0 else (sonine_polynomial(k, al, e1 / 2) + sonine_polynomial(k, al, e2 / 2))
            for p in (1, 2, 3, 4):
                x = flux * (e1p ** p + e2p ** p - e1 ** p - e2 ** p) * wk
                s, s2 = sums.get((k, p), (0.0, 0.0))
                sums[(k, p)] = (s + x.sum(), s2 + (x * x).sum())
        n_total += n
    for (k, p), (s, s2) in sums.items():
        mean = s / n_total
        se = math.sqrt(max(s2 / n_total - mean * mean, 0.0) / n_total)
        poly = sp.Poly(lam[2 * p].subs(cn, sp.Rational(9, 10)), a2, a3, a4)
        mon = {0: (0, 0, 0), 2: (1, 0, 0), 3: (0, 1, 0), 4: (0, 0, 1)}[k]
        want = float(poly.coeff_monomial(mon))
        assert abs(mean - want) <= 5 * se, (D, k, p, mean, want, se)
