"""The kinetic theory (Sec. III): three solvers against each other and against closed forms."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from roughgas import theory
from roughgas.theory import asymptotics
from conftest import rel_err

SOLVERS = ("exact", "heyoka", "scipy")
dims = st.sampled_from([2, 3])
rs = st.floats(0.0, 1.0)
betas = st.floats(-1.0, 1.0)
TAUS = np.logspace(-2, 6, 25)


def energy(dim, T, R):
    """E / N in units of T_tr(0): (D/2) T + ((2D - 3)/2) R."""
    return dim / 2 * np.asarray(T) + (2 * dim - 3) / 2 * np.asarray(R)


# ---- closed forms, looped over every solver ----------------------------------------------------
@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("r", [0.0, 0.6, 0.99])
def test_smooth_particles_follow_haff_law(solver, dim, r):
    """beta = -1: B = C = 0, so T = (1 + A tau / 2)^-2 exactly and R stays at R0."""
    A = theory.constants(dim, r, -1.0).A
    out = theory.solve(dim, r, -1.0, TAUS, solver=solver, R0=0.3)
    assert rel_err(out["T"], (1 + A * TAUS / 2) ** -2) < 1e-11
    assert rel_err(out["R"], np.full_like(TAUS, 0.3)) < 1e-13


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("beta", [-1.0, 1.0])
def test_elastic_limits_conserve_energy(solver, dim, beta):
    """r = 1 and beta = +-1 conserve the total energy (D/2) T + ((2D-3)/2) R."""
    out = theory.solve(dim, 1.0, beta, TAUS, solver=solver, R0=0.0)
    assert rel_err(energy(dim, out["T"], out["R"]), np.full_like(TAUS, dim / 2)) < 1e-11


@pytest.mark.parametrize("solver", SOLVERS)
def test_perfectly_rough_elastic_reaches_equipartition(solver):
    """r = 1, beta = 1 relaxes to T = R (K = 1 in 2D since 2C - A = B ... checked numerically)."""
    for dim in (2, 3):
        c = theory.constants(dim, 1.0, 1.0)
        out = theory.solve(dim, 1.0, 1.0, [1e4], solver=solver)
        assert rel_err(out["T"] / out["R"], [c.K]) < 1e-10
        assert abs(c.K - 1.0) < 1e-14


# ---- the three solvers agree over the whole parameter domain ----------------------------------
@settings(max_examples=40)
@given(dim=dims, r=rs, beta=betas)
def test_solvers_agree(dim, r, beta):
    """Integrators at local tolerance 1e-13; DOP853 at 1e-12 accumulates 2e-10 of global error
    over the long slow relaxation of near-elastic rough particles (measured)."""
    exact = theory.solve(dim, r, beta, TAUS, solver="exact")
    for solver in ("heyoka", "scipy"):
        out = theory.solve(dim, r, beta, TAUS, solver=solver, rtol=1e-13)
        assert rel_err(out["T"], exact["T"]) <= 1e-10, solver
        assert rel_err(out["R"], exact["R"]) <= 1e-10, solver


@pytest.mark.parametrize("T0,R0", [(1e-8, 1.0), (1.0, 1e-8), (1.0, 5.0), (0.2, 0.0)])
@pytest.mark.parametrize("dim", [2, 3])
def test_solvers_agree_far_from_the_papers_initial_state(dim, T0, R0):
    exact = theory.solve(dim, 0.9, 0.3, TAUS, solver="exact", T0=T0, R0=R0)
    for solver in ("heyoka", "scipy"):
        out = theory.solve(dim, 0.9, 0.3, TAUS, solver=solver, T0=T0, R0=R0, rtol=1e-13)
        assert rel_err(out["T"], exact["T"]) <= 1e-10, solver
        assert rel_err(out["R"], exact["R"]) <= 1e-10, solver


# ---- asymptotic constants ---------------------------------------------------------------------
@given(dim=dims, r=rs, beta=st.floats(-1.0, 1.0, exclude_min=True))
def test_K_is_the_fixed_point_of_eq16_and_F_is_A_minus_B_over_K(dim, r, beta):
    c = theory.constants(dim, r, beta)
    assume(c.B > 1e-300)
    K = c.K
    g = 2.0 if dim == 2 else 1.0
    # Eq. (16) (3D analogue with gamma = 1): dT/dR = (-A K + B) / (gamma (B K - C)) = K,
    # i.e. gamma B K^2 + (A - gamma C) K - B = 0; residual scaled by the size of its terms.
    terms = g * c.B * K * K + abs(c.A - g * c.C) * K + c.B
    assert abs(g * c.B * K * K + (c.A - g * c.C) * K - c.B) <= 1e-13 * terms
    assert K > 0
    assert abs(c.F - (c.A - c.B / K)) <= 1e-12 * (c.A + c.B / K)


@settings(max_examples=30)
@given(dim=dims, r=st.floats(0.0, 0.98), beta=st.floats(-0.95, 1.0))
def test_late_time_decay_has_slope_minus_two_and_eq19_prefactors(dim, r, beta):
    c = theory.constants(dim, r, beta)
    lam1, lam2, S, *_ = c.spectral
    assume(S >= 0.5 * c.F)  # the transient decays at least like (F tau)^-1
    # Eq. (19) tends to (F (tau + tau_s) / 2)^-2 with a shift tau_s of order 1/F: its relative
    # effect 2 tau_s / tau is below 1e-9 at F tau = 1e12.
    tau = np.array([1e12, 2e12]) / c.F
    out = theory.solve(dim, r, beta, tau, solver="exact")
    T, R = out["T"].to_numpy(), out["R"].to_numpy()
    slope_T = math.log(T[1] / T[0]) / math.log(2.0)
    slope_R = math.log(R[1] / R[0]) / math.log(2.0)
    assert abs(slope_T + 2) < 1e-6 and abs(slope_R + 2) < 1e-6
    assert rel_err(T, asymptotics.late_T(c, tau)) < 1e-6
    assert rel_err(R, asymptotics.late_R(c, tau)) < 1e-6


@given(dim=dims, r=rs, beta=betas)
def test_short_time_slopes(dim, r, beta):
    c = theory.constants(dim, r, beta)
    assume(c.A > 1e-6)
    tau = 1e-7
    out = theory.solve(dim, r, beta, [tau], solver="exact")
    T, R = float(out["T"].iloc[0]), float(out["R"].iloc[0])
    assert abs((1 - T) / tau - c.A) <= 1e-5 * c.A
    # T = 1 - A tau, R = 2 B tau (2D) or B tau (3D)
    assert abs(R - c.slope_R * tau) <= 1e-5 * c.slope_R * tau + 1e-300


def test_K_and_F_are_undefined_for_smooth_particles():
    c = theory.constants(2, 0.9, -1.0)
    with pytest.raises(theory.UndefinedQuantityError, match="beta = -1"):
        c.K
    with pytest.raises(theory.UndefinedQuantityError):
        c.F


# ---- the paper's numbers ----------------------------------------------------------------------
def test_fig1_maxima_2d():
    """Sec. III A: beta_tr^max ~ 0.17 and beta_rot^max ~ -0.29 at r = 0.99."""
    assert abs(asymptotics.beta_max(2, 0.99, "tr") - 0.17) < 0.005
    assert abs(asymptotics.beta_max(2, 0.99, "rot") + 0.29) < 0.005


def test_alpha_of_eq25():
    """3D, r = 0.6, beta = -0.9: alpha = 2C/A ~ 0.396 from the exact constants, which is the
    paper's number (the approximations beside Eq. (25) would give 0.446 instead)."""
    c = theory.constants(3, 0.6, -0.9)
    assert abs(c.alpha - 0.396) < 5e-4


def test_contact_g():
    """g(2a) ~ 1.58 at rho = 0.25 in 2D, Eq. (23); Eq. (24) in 3D against its own first form."""
    assert abs(theory.contact_g(2, 0.25) - 1.58) < 0.005
    for rho in (0.01, 0.087, 0.23):
        lhs = ((1 + rho + rho ** 2 - rho ** 3) / (1 - rho) ** 3 - 1) / (4 * rho)
        assert abs(theory.contact_g(3, rho) - lhs) < 1e-13


def test_tau_is_twice_enskog_frequency_in_2d_and_four_thirds_in_3d():
    for dim, factor in ((2, 2.0), (3, 4.0 / 3.0)):
        nu_E = theory.time_scale(dim, 0.2) / 2  # T = 1
        assert abs(theory.tau_from_t(dim, 0.2, 1.0) - factor * nu_E) < 1e-14 * nu_E


def test_invalid_input_is_refused_clearly():
    with pytest.raises(ValueError, match="restitution"):
        theory.constants(2, 1.2, 0.0)
    with pytest.raises(ValueError, match="tangential"):
        theory.constants(3, 0.9, -1.5)
    with pytest.raises(ValueError, match="solver"):
        theory.solve(2, 0.9, 0.0, [1.0], solver="euler")
    with pytest.raises(ValueError, match="T0"):
        theory.solve(2, 0.9, 0.0, [1.0], T0=0.0)
    with pytest.raises(ValueError, match="dimension"):
        theory.constants(4, 0.9, 0.0)
