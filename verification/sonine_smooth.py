"""How accurate is van Noije & Ernst's first Sonine a2 of smooth inelastic particles?  The
second, third and fourth Sonine approximations, derived exactly from the project's collision
rule, answer it.

One abstraction: :func:`smooth_hcs` gives the cumulants (a2, ..., a5) of the homogeneous cooling
state of smooth inelastic disks or spheres (beta = -1) under the Boltzmann-Enskog equation
(molecular chaos, as DSMC keeps it), in the Sonine approximation of a chosen order n = 1 .. 4:

    f(c) = f_M(c) [1 + a2 S2(c^2) + ... + a_(n+1) S_(n+1)(c^2)],   c = v / sqrt(2 T),

S_k the Sonine (generalized Laguerre) polynomials of order al = D/2 - 1,
S_k(x) = sum_j (-1)^j binom(k + al, k - j) x^j / j! (:func:`sonine_polynomial`; S2(x) =
(al+1)(al+2)/2 - (al+2) x + x^2/2, S3(x) = (al+1)(al+2)(al+3)/6 - (al+2)(al+3) x/2 +
(al+3) x^2/2 - x^3/6), so that a2 = (D/(D+2)) <v^4>/<v^2>^2 - 1 is the cumulant a20 that the
engines measure.

* ``order=1, linear=True``: a3 = 0 and every product of cumulants dropped: van Noije & Ernst,
  Granular Matter 1, 57 (1998), a2 = 16(1-r)(1-2r^2)/(9 + 24D - r(41 - 8D) + 30 r^2 (1 - r))
  (reproduced exactly: tests/test_sonine_smooth.py);
* ``order=2, linear=True``: a2 and a3 from the stationarity of <v^4> and <v^6>, products
  dropped (the second Sonine approximation, as in Brilliantov & Poeschel, EPL 74, 424 (2006));
* ``order=3, linear=True``: a2, a3 and a4 from <v^4>, <v^6> and <v^8>; ``order=4``: a2 .. a5
  from <v^4> .. <v^10>;
* ``linear=False``: the same conditions with the exact collisional moments of the Sonine
  density (quadratic in the a's), solved by Newton's method (order 3 in 3D: about 40 s of
  sympy, order 4 in 2D 12 s and in 3D minutes; the linear theory needs the linear part of the
  weight only: order 4 in 3D 6 s).

The distance of an order to the highest one estimates its truncation error, and the last
correction that of the highest: the accuracy of van Noije & Ernst's a2 that the literature
reachable here does not state as a number (tests/test_dsmc.py, against DSMC: for r >= 0.6 the
fourth order is within 1.6 standard errors of DSMC, and for r >= 0.7 its last correction is
below 3e-4; at r = 0.5 and 0.4 the orders alternate without settling, and DSMC lies between the
second and the third).

Derivation (as :mod:`.sonine_derivation`, which it follows): the rate of change of <psi> is
proportional to E_M[(1 + W(1))(1 + W(2)) |g_x| Theta(-g_x) (psi(v1') + psi(v2') - psi(v1) -
psi(v2))] with the contact normal fixed at e_x (isotropy), E_M the expectation over two
Maxwellians at T = 1 (v1 = G + g/2, v2 = G - g/2, G ~ N(0, 1/2), g ~ N(0, 2) per component),
W = a2 S2 + ... + a_(n+1) S_(n+1) of one particle, and the collision the project's rule
``roughgas.core.physics.collide_smooth_2d/3d`` evaluated on polynomials.  Every term is a
product of Gaussian moments and of half-line moments of g_x, whose common factor 1/sqrt(pi)
cancels in the stationarity conditions

    Lambda_2p / <v^2p> = p Lambda_2 / <v^2>,   p = 2, ..., n + 1

(the scaled moments <v^k>/<v^2>^(k/2) are constant in the cooling state), with <v^2> = D,
<v^4> = D(D+2)(1 + a2), <v^6> = D(D+2)(D+4)(1 + 3 a2 - a3), <v^8> = D(D+2)(D+4)(D+6)(1 + 6 a2 -
4 a3 + a4), in general <v^2p> = D(D+2)...(D+2p-2)(1 + sum_k (-1)^k binom(p, k) a_k) (computed
here from the density).
Needs sympy (the test extra).
"""
from __future__ import annotations

import functools
import math

import numpy as np
import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.rings import ring

from roughgas.core import physics
from roughgas.verification.sonine_derivation import _gauss, _halfline


#: the highest order: the four-term density, a2 .. a5
MAX_ORDER = 4


def sonine_polynomial(k: int, al, x):
    """S_k of order al in x = c^2: the generalized Laguerre polynomial
    sum_j (-1)^j binom(k + al, k - j) x^j / j!  (S2, S3 of the module docstring; x may be a
    sympy symbol or an element of a polynomial ring, al a rational)."""
    out = 0
    for j in range(k + 1):
        b = 1
        for t in range(k - j):           # binom(k + al, k - j) for rational al
            b = b * (k + al - t) / (t + 1)
        out = out + (-1) ** j * b * x ** j / math.factorial(j)
    return out


def collisional_moments(dim: int, order: int = 2, linear: bool = False):
    """{k: sympy polynomial in cn, a2, ..., a_(order+1)} of sqrt(pi) Lambda_k for psi = v^k,
    k = 2, 4, ..., 2 (order + 1), and {k: <v^k>} of the Sonine density (polynomials in the
    a's).  linear: the two-particle weight (1 + W(1))(1 + W(2)) taken as 1 + W(1) + W(2), so
    that the Lambda_k are exact to first order in the a's only (all the linear theory needs,
    and far fewer terms: the third order in 3D takes seconds instead of about a minute)."""
    if order not in range(1, MAX_ORDER + 1):
        raise ValueError(f"order must be 1, 2, 3 or 4, not {order}")
    return _collisional_moments(int(dim), int(order), bool(linear))


@functools.lru_cache(maxsize=None)
def _collisional_moments(dim: int, order: int, linear: bool):
    """:func:`collisional_moments`, cached on the normalised arguments (so that (D) and
    (D, 2, False) are one entry)."""
    top = order + 1
    names = ["Gx", "Gy", "gx", "gy"] if dim == 2 else ["Gx", "Gy", "Gz", "gx", "gy", "gz"]
    anames = [f"a{k}" for k in range(2, top + 1)]
    R, *gens = ring(",".join(names + ["cn"] + anames), QQ)
    nv = len(names)
    G, g = gens[:dim], gens[dim:nv]
    cn = gens[nv]
    A = gens[nv + 1:]
    half = QQ(1, 2)
    v1 = [G[i] + half * g[i] for i in range(dim)]
    v2 = [G[i] - half * g[i] for i in range(dim)]
    if dim == 2:
        out = physics.collide_smooth_2d(1, 0, v1[0], v1[1], v2[0], v2[1], cn)
    else:
        out = physics.collide_smooth_3d(1, 0, 0, *v1, *v2, cn)
    v1p, v2p = list(out[:dim]), list(out[dim:])

    def sq(v):
        return sum((x * x for x in v), R.zero)

    al = QQ(dim, 2) - 1

    def excess(v):
        x = half * sq(v)                       # c^2 = v^2/2 at T = 1
        return sum((A[k - 2] * sonine_polynomial(k, al, x) for k in range(2, top + 1)), R.zero)

    W1, W2 = excess(v1), excess(v2)
    w = 1 + W1 + W2 if linear else (1 + W1) * (1 + W2)
    e1, e2, e1p, e2p = sq(v1), sq(v2), sq(v1p), sq(v2p)
    gn_index = dim                             # g_x: the normal component
    syms = sp.symbols(["cn"] + anames)

    def expect(poly):
        acc = {}
        for mon, coeff in poly.terms():
            val = QQ(1)
            for i in range(nv):
                k = mon[i]
                if k == 0:
                    continue
                if i == gn_index:
                    val *= _halfline(k)   # sqrt(pi) E[|x| Theta(-x) x^k], x ~ N(0, 2); raises if k is odd
                else:
                    val *= _gauss(k, QQ(1, 2) if i < dim else QQ(2))
                    if val == 0:
                        break
            if val == 0:
                continue
            key = mon[nv:]
            acc[key] = acc.get(key, 0) + coeff * val
        return sp.expand(sp.Add(*[sp.Rational(int(c.numerator), int(c.denominator))
                                  * sp.Mul(*[s_ ** e for s_, e in zip(syms, k)])
                                  for k, c in acc.items() if c != 0]))

    lam = {}
    for k in range(2, 2 * top + 1, 2):
        p = k // 2
        dpsi = e1p ** p + e2p ** p - e1 ** p - e2 ** p
        # |g_x| Theta(-g_x) is in the half-line moments; the g_x < 0 side is the approach
        lam[k] = expect(w * dpsi)
    # the moments of one particle's density: v ~ N(0, 1) per component times (1 + W)
    mom = {}
    x = sp.symbols("x", positive=True)       # c^2, Gamma(D/2) distributed under f_M
    al_ = sp.Rational(dim, 2) - 1
    dens = sp.expand(1 + sum(a * sonine_polynomial(k, al_, x) for k, a in zip(range(2, top + 1), syms[1:])))
    shape = sp.Rational(dim, 2)
    for k in range(2, 2 * top + 1, 2):
        poly = sp.Poly(sp.expand(dens * x ** (k // 2)), x)
        val = sum(c * sp.gamma(shape + e[0]) / sp.gamma(shape) for e, c in zip(poly.monoms(), poly.coeffs()))
        mom[k] = sp.expand(2 ** (k // 2) * val)  # v^k = (2 c^2)^(k/2)
    return lam, mom


def smooth_hcs(dim: int, r: float, order: int = 2, linear: bool = True) -> tuple[float, ...]:
    """The cumulants of the cooling state of smooth particles of normal restitution r in the
    Sonine approximation of this order (see the module docstring): (a2, 0.0) for order 1,
    (a2, a3) for order 2, (a2, ..., a_(order+1)) above, from the stationarity of the scaled
    moments <v^2p> / <v^2>^p, p = 2 .. order + 1."""
    if order not in range(1, MAX_ORDER + 1):
        raise ValueError(f"order must be 1, 2, 3 or 4, not {order}")
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 (disks) or 3 (spheres), not {dim}")
    if not (0.0 <= r <= 1.0):
        raise ValueError(f"the normal restitution r must be in [0, 1], not {r}")
    lam, M = collisional_moments(dim, order, linear)
    cn_ = sp.Symbol("cn")
    unknowns = list(sp.symbols([f"a{k}" for k in range(2, order + 2)]))
    cn = (1 + sp.Rational(repr(float(r)))) / 2     # r as the decimal it is written as (0.9 -> 9/10)
    L = {k: sp.expand(v.subs(cn_, cn)) for k, v in lam.items()}
    eqs = [sp.expand(L[2 * p] * M[2] - p * L[2] * M[2 * p]) for p in range(2, order + 2)]
    lin = []
    for e in eqs:
        P = sp.Poly(e, *unknowns)
        lin.append(sum(c * sp.Mul(*[u ** m for u, m in zip(unknowns, mon)])
                       for mon, c in zip(P.monoms(), P.coeffs()) if sum(mon) <= 1))
    sol = sp.solve(lin, unknowns, dict=True)[0]
    x = [float(sol[u]) for u in unknowns]
    if not linear:
        # Newton's method on the quadratic system, from the linear solution
        F = sp.lambdify(unknowns, sp.Matrix(eqs), "numpy")
        J = sp.lambdify(unknowns, sp.Matrix(eqs).jacobian(sp.Matrix(unknowns)), "numpy")
        for _ in range(50):
            step = np.linalg.solve(np.array(J(*x), float), np.array(F(*x), float).ravel())
            x = [float(xi - si) for xi, si in zip(x, step)]
            if np.max(np.abs(step)) <= 1e-15 * max(1.0, max(abs(xi) for xi in x)):
                break
        else:
            raise ArithmeticError(f"Newton's method did not converge (D = {dim}, r = {r}): {x}")
    return (x[0], 0.0) if order == 1 else tuple(x)


def van_noije_ernst_a2(dim: int, r: float) -> float:
    """The closed form of the first Sonine a2 (van Noije & Ernst 1998)."""
    return 16 * (1 - r) * (1 - 2 * r * r) / (9 + 24 * dim - r * (41 - 8 * dim) + 30 * r * r * (1 - r))


if __name__ == "__main__":  # a table
    for D in (2, 3):
        for r in (0.99, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4):
            a1 = smooth_hcs(D, r, order=1)[0]
            a2l, a3l = smooth_hcs(D, r, order=2)
            a2n, a3n = smooth_hcs(D, r, order=2, linear=False)
            b2, b3, b4 = smooth_hcs(D, r, order=3)
            c = smooth_hcs(D, r, order=4)
            print(f"D={D} r={r}: first {a1:+.5f} (vNE {van_noije_ernst_a2(D, r):+.5f}); "
                  f"second linear a2 {a2l:+.5f} a3 {a3l:+.5f}; nonlinear a2 {a2n:+.5f} a3 {a3n:+.5f}; "
                  f"third linear a2 {b2:+.5f} a3 {b3:+.5f} a4 {b4:+.5f}; fourth a2 {c[0]:+.5f} a5 {c[3]:+.5f}")
