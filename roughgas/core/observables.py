"""Observables as a registry: a name maps to one function of a snapshot and the scene.

One abstraction: :data:`OBSERVABLES`.  The runner computes the temperatures and the observables a
scene asks for at the sample times, from the engine's :class:`~.engine.Snapshot`, for every
engine in one order, so the engines agree on them by construction; nothing is computed for an
observable nobody asked for.  Adding an observable is one function and one line here.

The sums are plain left-to-right loops (compiled, the same for every engine), so an energies.csv
does not depend on how an engine stores its arrays.

The cumulants (issue 14) use the velocities relative to the centre of mass, c = v - V with V the
mean velocity, and the spins omega as they are; <.> is the mean over the N particles:

* ``a20`` = (D/(D+2)) <c^4>/<c^2>^2 - 1, the translational fourth cumulant;
* ``a02`` = (d_r/(d_r+2)) <omega^4>/<omega^2>^2 - 1, d_r = 2D - 3 (1 for disks, 3 for spheres);
* ``a11`` = <c^2 omega^2>/(<c^2><omega^2>) - 1;
* ``vw_alignment`` (3D only) = <(c.omega)^2>/<c^2 omega^2>, 1/3 without correlation.

All vanish (``vw_alignment`` is 1/3) for independent Maxwellians.  Where one is undefined (no
spins, or all spins zero as right after the quench, where it is 0/0) its value is NaN, without
an error or a warning.

The observables of the spatial instability (issue 15) need positions, so only the event-driven
engines have them (``Observable.needs_positions``; the runner refuses them for an engine
without positions):

* ``flow_energy`` = sum_cells N_c |u_c - V|^2 / sum_i |v_i - V|^2, the fraction of the
  translational kinetic energy in the coarse-grained flow field u_c (the mean velocity of the
  N_c particles in cell c) on the grid of :func:`flow_grid` (cells at least
  :data:`FLOW_CELL_FREE_PATHS` mean free paths and :data:`FLOW_CELL_PARTICLES` particles wide).
  For a homogeneous gas with independent velocities its mean is (M - 1)/(N - 1) with M the
  number of occupied cells (each occupied cell's mean carries one particle's share of thermal
  energy, less the global mean); vortices make it grow.
* ``density_contrast`` = S(k_min) / S_hom, the structure factor S(k) = |sum_j exp(i k.x_j)|^2 / N
  averaged over the D smallest wavevectors k = (2 pi / L) e_alpha of the box, divided by its
  homogeneous (equilibrium elastic fluid) value S_hom = S(k -> 0) = [d(phi Z)/d phi]^(-1) from
  the equation of state Z = 1 + 2^(D-1) phi g(2a) with g(2a) of Eqs. (23)/(24) (the
  compressibility route: Henderson's equation of state in 2D, Carnahan-Starling in 3D).  1 for
  a homogeneous gas; clusters make it grow.

The distributions (``roughgas run --distributions``): :func:`distribution` histograms the speed
|v - V| in units of sqrt(2 T) with T = <c^2>/D, or the spin magnitude |omega| in units of
sqrt(2 T_rot / I) = sqrt(2 <omega^2> / d_r), in bins of width :data:`BIN_WIDTH` from 0 to past
the largest value present (at least to :data:`MIN_X_MAX`), so that every particle is counted
and no tail is cut.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import physics
from .jit import jit
from .units import (mean_free_path, moment_of_inertia, number_density, pair_correlation_at_contact,
                    rotational_degrees_of_freedom)

__all__ = ["Observable", "OBSERVABLES", "flow_grid", "mean_free_path", "homogeneous_structure_factor",
           "FLOW_CELL_FREE_PATHS", "FLOW_CELL_PARTICLES", "temperatures", "sum_squares", "sum_fourth_of_norms",
           "centre_of_mass_moments", "distribution", "BINS_PER_UNIT", "BIN_WIDTH", "MIN_X_MAX",
           "DISTRIBUTION_QUANTITIES", "times_power_of_two"]

sum_squares = jit(physics.sum_squares)
sum_fourth_of_norms = jit(physics.sum_fourth_of_norms)


def temperatures(snap, scene) -> tuple[float, float]:
    """T = T_tr = sum v^2 / (N D) and R = T_rot = I sum w^2 / (N (2D - 3)); R = 0 without spins."""
    N, D = snap.velocities.shape
    T = sum_squares(snap.velocities) / (N * D)
    if snap.spins is None:
        return T, 0.0
    I = moment_of_inertia(scene.q)
    return T, I * sum_squares(snap.spins) / (N * rotational_degrees_of_freedom(D))


def kurtosis(snap, scene) -> float:
    """<v^4>/<v^2>^2 of the translational velocities (2 in 2D, 5/3 in 3D for a Maxwellian)."""
    v = _unit_scaled(snap.velocities)
    v2 = sum_squares(v)
    return _ratio(v.shape[0] * sum_fourth_of_norms(v), v2 * v2)   # NaN for a gas at rest


# ---- the cumulants ----------------------------------------------------------------------------
@jit
def _mean3(a):
    """The mean of the (at most 3) columns of an (N, k) array, left to right; 0 for missing ones."""
    N, k = a.shape
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for i in range(N):
        s0 += a[i, 0]
        if k > 1:
            s1 += a[i, 1]
        if k > 2:
            s2 += a[i, 2]
    return s0 / N, s1 / N, s2 / N


@jit
def _translational_sums(v, V0, V1, V2):
    """sum c^2 and sum c^4 over particles, c = v - V (left to right); v has 1 to 3 columns
    (spins of disks: 1)."""
    N, D = v.shape
    s2 = 0.0
    s4 = 0.0
    for i in range(N):
        c2 = (v[i, 0] - V0) ** 2
        if D > 1:
            c2 += (v[i, 1] - V1) ** 2
        if D > 2:
            c2 += (v[i, 2] - V2) ** 2
        s2 += c2
        s4 += c2 * c2
    return s2, s4


@jit
def _joint_sums(v, V0, V1, V2, w):
    """sum c^2, c^4, w^2, w^4, c^2 w^2 and (c.w)^2 over particles, c = v - V (left to right);
    (c.w) only where both have 3 components (0 otherwise: in 2D omega is normal to the plane)."""
    N, D = v.shape
    k = w.shape[1]
    s_c2 = 0.0
    s_c4 = 0.0
    s_w2 = 0.0
    s_w4 = 0.0
    s_c2w2 = 0.0
    s_cw2 = 0.0
    for i in range(N):
        c0 = v[i, 0] - V0
        c1 = v[i, 1] - V1 if D > 1 else 0.0
        c2_ = v[i, 2] - V2 if D > 2 else 0.0
        c2 = c0 * c0 + c1 * c1 + c2_ * c2_
        w2 = 0.0
        for d in range(k):
            w2 += w[i, d] * w[i, d]
        cw = 0.0
        if D == 3 and k == 3:
            cw = c0 * w[i, 0] + c1 * w[i, 1] + c2_ * w[i, 2]
        s_c2 += c2
        s_c4 += c2 * c2
        s_w2 += w2
        s_w4 += w2 * w2
        s_c2w2 += c2 * w2
        s_cw2 += cw * cw
    return s_c2, s_c4, s_w2, s_w4, s_c2w2, s_cw2


def centre_of_mass_moments(snap) -> dict:
    """The means <c^2>, <c^4> and, with spins, <w^2>, <w^4>, <c^2 w^2>, <(c.w)^2>, c = v - V."""
    return _moments(np.ascontiguousarray(snap.velocities, dtype=np.float64),
                    None if snap.spins is None else np.ascontiguousarray(snap.spins, dtype=np.float64))


def _moments(v, w) -> dict:
    N = v.shape[0]
    V = _mean3(v)
    if w is None:
        s2, s4 = _translational_sums(v, *V)
        return {"c2": s2 / N, "c4": s4 / N}
    sums = _joint_sums(v, *V, w)
    return dict(zip(("c2", "c4", "w2", "w4", "c2w2", "cw2"), (s / N for s in sums)))


def _scaled_moments(snap) -> dict:
    """:func:`centre_of_mass_moments` of the velocities and the spins each scaled by a power of
    two (:func:`_unit_scaled`): the ratios that the cumulants take of them are those of the
    physical values, at any temperature."""
    return _moments(_unit_scaled(snap.velocities),
                    None if snap.spins is None else _unit_scaled(snap.spins))


def _unit_scaled(a: np.ndarray) -> np.ndarray:
    """a times the power of two that brings max |a| into [1/2, 1): exact (a power of two), and
    what makes the ratios of fourth moments scale-free in floating point too.  Without it, the
    fourth powers of the velocities of a gas cooled to T ~ 1e-150 (DSMC keeps cooling exactly
    far beyond) underflow: a20 drifted to -0.5 and then NaN (measured, 2D, r = 0.5)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    m = float(np.max(np.abs(a))) if a.size else 0.0
    if m == 0.0 or not math.isfinite(m):
        return a
    # (a power of two beyond the normal float64 range, for max |a| below 2^-1022: ldexp)
    return times_power_of_two(a, -math.frexp(m)[1])


def times_power_of_two(a: np.ndarray, e: int) -> np.ndarray:
    """a * 2^e as a new array, bit for bit np.ldexp(a, e) (a product with a power of two is
    rounded once, as ldexp's result is), but as one multiplication where 2^e is a normal float64:
    numpy's ldexp is not vectorized and took 4 times as long on the strided views of the packed
    record (N = 10^6)."""
    if -1022 <= e <= 1023:
        return a * math.ldexp(1.0, e)
    return np.ldexp(a, e)


def _ratio(a: float, b: float) -> float:
    """a / b, NaN where b = 0 (undefined, 0/0), without a warning or an error."""
    return a / b if b != 0.0 else math.nan


def a20(snap, scene) -> float:
    """(D/(D+2)) <c^4>/<c^2>^2 - 1, c = v - V (0 for a Maxwellian)."""
    v = _unit_scaled(snap.velocities)
    N, D = v.shape
    s2, s4 = _translational_sums(v, *_mean3(v))
    return D / (D + 2.0) * _ratio(s4 / N, (s2 / N) * (s2 / N)) - 1.0


def a02(snap, scene) -> float:
    """(d_r/(d_r+2)) <w^4>/<w^2>^2 - 1, d_r = 2D - 3 (0 for a Maxwellian); NaN without spins."""
    if snap.spins is None:
        return math.nan
    dr = rotational_degrees_of_freedom(snap.velocities.shape[1])
    w = _unit_scaled(snap.spins)
    s2, s4 = _translational_sums(w, 0.0, 0.0, 0.0)
    N = w.shape[0]
    return dr / (dr + 2.0) * _ratio(s4 / N, (s2 / N) * (s2 / N)) - 1.0


def a11(snap, scene) -> float:
    """<c^2 w^2>/(<c^2><w^2>) - 1 (0 without correlation); NaN without spins."""
    if snap.spins is None:
        return math.nan
    m = _scaled_moments(snap)
    return _ratio(m["c2w2"], m["c2"] * m["w2"]) - 1.0


def vw_alignment(snap, scene) -> float:
    """<(c.w)^2>/<c^2 w^2> (1/3 without correlation), 3D only; NaN without spins or in 2D."""
    if snap.spins is None or snap.velocities.shape[1] != 3:
        return math.nan
    m = _scaled_moments(snap)
    return _ratio(m["cw2"], m["c2w2"])


# ---- the distributions ------------------------------------------------------------------------
#: bins of width 1/BINS_PER_UNIT thermal units, from 0 to at least MIN_X_MAX and past the largest
BINS_PER_UNIT = 20
BIN_WIDTH = 1.0 / BINS_PER_UNIT
MIN_X_MAX = 6.0
_MIN_BINS = int(round(MIN_X_MAX * BINS_PER_UNIT))
#: quantity -> what is histogrammed
DISTRIBUTION_QUANTITIES = ("v", "omega")


@jit
def _norms(a, V0, V1, V2, out):
    """out[i] = |a_i - V|; returns (sum of |a_i - V|^2, max |a_i - V|), left to right."""
    N, k = a.shape
    s = 0.0
    top = 0.0
    for i in range(N):
        q = (a[i, 0] - V0) ** 2
        if k > 1:
            q += (a[i, 1] - V1) ** 2
        if k > 2:
            q += (a[i, 2] - V2) ** 2
        s += q
        out[i] = math.sqrt(q)
        if out[i] > top:
            top = out[i]
    return s, top


@jit
def _histogram(norms, unit, counts):
    """counts[j] += 1 for the bin j = floor(x * BINS_PER_UNIT) of x = norm / unit (the last bin
    takes anything past it, which the bin count of :func:`distribution` rules out)."""
    nb = counts.shape[0]
    for i in range(norms.shape[0]):
        j = int(math.floor(norms[i] / unit * BINS_PER_UNIT))
        if j > nb - 1:
            j = nb - 1
        counts[j] += 1


def distribution(snap, scene, quantity: str):
    """The histogram (int64 counts; bin j is [j, j + 1) * BIN_WIDTH thermal units) of the speed
    |v - V| in units of sqrt(2 T), T = <|v - V|^2>/D (``"v"``), or of the spin magnitude |omega|
    in units of sqrt(2 T_rot / I) = sqrt(2 <omega^2>/d_r) (``"omega"``).  The bins reach past the
    largest value (and at least to MIN_X_MAX), so the counts sum to N.  None where the thermal
    unit is undefined: no spins, all spins zero (right after the quench), or all velocities equal."""
    if quantity == "v":
        a = np.ascontiguousarray(snap.velocities, dtype=np.float64)
        V = _mean3(a)
    elif quantity == "omega":
        if snap.spins is None:
            return None
        a = np.ascontiguousarray(snap.spins, dtype=np.float64)
        V = (0.0, 0.0, 0.0)
    else:
        raise ValueError(f"unknown distribution quantity {quantity!r}; known: "
                         f"{', '.join(DISTRIBUTION_QUANTITIES)}")
    N, k = a.shape
    norms = np.empty(N)
    s, top = _norms(a, *V, norms)
    if not s > 0.0:
        return None
    unit = math.sqrt(2.0 * s / (N * k))
    nbins = max(_MIN_BINS, int(math.floor(top / unit * BINS_PER_UNIT)) + 1)
    counts = np.zeros(nbins, dtype=np.int64)
    _histogram(norms, unit, counts)
    return counts


# ---- the spatial instability: flow field and density modes ------------------------------------
#: the cells of the flow field are at least this many mean free paths wide ...
FLOW_CELL_FREE_PATHS = 4.0
#: ... and hold at least this many particles on average (so that a cell mean is a flow velocity)
FLOW_CELL_PARTICLES = 16.0


def flow_grid(scene) -> int:
    """Cells per side of the flow field's grid: the box divided into cells at least
    FLOW_CELL_FREE_PATHS mean free paths and FLOW_CELL_PARTICLES particles wide (1 if the box is
    smaller: then the flow field is the centre-of-mass motion and flow_energy is 0)."""
    D, phi, L = scene.dimension, scene.volume_fraction, scene.box_length
    width = max(FLOW_CELL_FREE_PATHS * mean_free_path(D, phi),
                (FLOW_CELL_PARTICLES / number_density(D, phi)) ** (1.0 / D))
    return max(1, int(math.floor(L / width)))


def homogeneous_structure_factor(dim: int, volume_fraction: float) -> float:
    """S(k -> 0) = 1 / (d(phi Z)/d phi) of the elastic hard-particle fluid, Z = 1 + 2^(D-1) phi g
    with g of Eqs. (23)/(24); d(phi Z)/d phi = 1 + 2^(D-1) (2 phi g + phi^2 g'), g' in closed
    form.  1 in the dilute limit."""
    p = float(volume_fraction)
    g = pair_correlation_at_contact(dim, p)
    if dim == 2:
        dg = -7.0 / 16.0 / (1.0 - p) ** 2 + 2.0 * (1.0 - 7.0 * p / 16.0) / (1.0 - p) ** 3
    else:
        dg = -0.5 / (1.0 - p) ** 3 + 3.0 * (1.0 - p / 2.0) / (1.0 - p) ** 4
    return 1.0 / (1.0 + 2.0 ** (dim - 1) * (2.0 * p * g + p * p * dg))


@jit
def _flow_sums(x, v, L, m, counts, sums):
    """sum_i |v_i - V|^2 and sum_cells |S_c - N_c V|^2 / N_c with S_c the velocity sum of cell c
    on an m^D grid (cells in row-major order; left to right)."""
    N, D = v.shape
    V0, V1, V2 = 0.0, 0.0, 0.0
    for i in range(N):
        V0 += v[i, 0]
        V1 += v[i, 1]
        if D == 3:
            V2 += v[i, 2]
    V0 /= N
    V1 /= N
    V2 /= N
    e_tr = 0.0
    for i in range(N):
        c = 0
        for d in range(D):
            k = int(math.floor(x[i, d] / L * m))
            if k >= m:
                k = m - 1
            if k < 0:
                k = 0
            c = c * m + k
        counts[c] += 1
        c0 = v[i, 0] - V0
        c1 = v[i, 1] - V1
        c2 = v[i, 2] - V2 if D == 3 else 0.0
        sums[c, 0] += c0
        sums[c, 1] += c1
        sums[c, 2] += c2
        e_tr += c0 * c0 + c1 * c1 + c2 * c2
    e_flow = 0.0
    for c in range(counts.shape[0]):
        if counts[c] > 0:
            e_flow += (sums[c, 0] ** 2 + sums[c, 1] ** 2 + sums[c, 2] ** 2) / counts[c]
    return e_tr, e_flow


def flow_energy(snap, scene) -> float:
    """The fraction of the translational kinetic energy in the coarse-grained flow field on the
    grid of :func:`flow_grid` (see the module docstring); NaN if all velocities are equal."""
    x = np.ascontiguousarray(snap.positions, dtype=np.float64)
    v = np.ascontiguousarray(snap.velocities, dtype=np.float64)
    m = flow_grid(scene)
    D = v.shape[1]
    counts = np.zeros(m ** D, dtype=np.int64)
    sums = np.zeros((m ** D, 3))
    e_tr, e_flow = _flow_sums(x, v, float(snap.box), m, counts, sums)
    return _ratio(e_flow, e_tr)


@jit
def _smallest_modes(x, L):
    """(1/N) sum_alpha |sum_j exp(i k_alpha x_j)|^2 / D for k_alpha = (2 pi / L) e_alpha."""
    N, D = x.shape
    k = 2.0 * math.pi / L
    s = 0.0
    for d in range(D):
        re = 0.0
        im = 0.0
        for j in range(N):
            re += math.cos(k * x[j, d])
            im += math.sin(k * x[j, d])
        s += re * re + im * im
    return s / (N * D)


def density_contrast(snap, scene) -> float:
    """S(k_min) / S_hom: the structure factor at the D smallest wavevectors of the box (averaged)
    over its homogeneous value (see the module docstring)."""
    x = np.ascontiguousarray(snap.positions, dtype=np.float64)
    S = _smallest_modes(x, float(snap.box))
    return S / homogeneous_structure_factor(scene.dimension, scene.volume_fraction)


@dataclass(frozen=True)
class Observable:
    function: Callable
    description: str
    #: the dimensions where it is defined; a scene of another dimension that asks for it is refused
    dimensions: tuple[int, ...] = (2, 3)
    #: it needs the particles' positions (engines without positions, DSMC, refuse it)
    needs_positions: bool = False


#: name -> observable; the name is the column of energies.csv
OBSERVABLES = {
    "kurtosis": Observable(kurtosis, "translational velocity kurtosis <v^4>/<v^2>^2 "
                                     "(2 in 2D and 5/3 in 3D for a Maxwellian)"),
    "a20": Observable(a20, "translational fourth cumulant (D/(D+2)) <c^4>/<c^2>^2 - 1, c = v - V "
                           "(0 for a Maxwellian)"),
    "a02": Observable(a02, "rotational fourth cumulant (d_r/(d_r+2)) <w^4>/<w^2>^2 - 1, d_r = 2D - 3 "
                           "(0 for a Maxwellian; NaN without spins or at R = 0)"),
    "a11": Observable(a11, "translation-rotation cumulant <c^2 w^2>/(<c^2><w^2>) - 1 "
                           "(0 without correlation; NaN without spins or at R = 0)"),
    "vw_alignment": Observable(vw_alignment, "alignment of velocity and spin <(c.w)^2>/<c^2 w^2> "
                                             "(1/3 without correlation; NaN without spins or at R = 0)",
                               dimensions=(3,)),
    "flow_energy": Observable(flow_energy, "fraction of the translational kinetic energy in the coarse-grained "
                                           "flow field (about (cells - 1)/(N - 1) when homogeneous; vortices "
                                           "make it grow)", needs_positions=True),
    "density_contrast": Observable(density_contrast, "structure factor at the smallest wavevectors of the box "
                                                     "over its homogeneous value (1 when homogeneous; clusters "
                                                     "make it grow)", needs_positions=True),
}
