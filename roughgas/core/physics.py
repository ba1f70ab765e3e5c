"""The physics of one collision and of one pair's free flight, as plain scalar Python.

This module is the single source of the floating-point operations that decide a run: the
collision rule, Eqs. (1)-(4), and the contact time of two particles in free flight.  The
reference engine calls these functions as Python; the fast engine compiles these very functions
with numba (``numba.njit(reference.physics.collide_2d)``), so both engines perform the same
operations in the same order and produce the same event sequence bit for bit.  Everything here
is therefore written in the subset of Python that numba compiles: floats, tuples, ``math``
(a helper called by those functions is marked ``register_jitable``, which leaves it plain
Python).

Conventions (units: m = 1, 2a = 1, so a = 1/2 and the contact distance is 1):
``n = (nx, ny[, nz])`` is the unit vector from particle 2 to particle 1 at contact
(the paper's r-hat from nu to mu, with particle 1 = mu and 2 = nu).  Spins are scalars in 2D
(the z component) and 3-vectors in 3D.
"""

from __future__ import annotations

import math

from numba.extending import register_jitable

INF = math.inf


# ------------------------------------------------------------------------ collision rule --
def collision_coefficients(r, beta, q, a):
    """(c_n, eta, c_w) of Eqs. (1)-(4): c_n = (1 + r)/2, eta = q(1 + beta)/(2q + 2),
    c_w = (1 + beta)/(a (2q + 2))."""
    return 0.5 * (1.0 + r), q * (1.0 + beta) / (2.0 * q + 2.0), (1.0 + beta) / (a * (2.0 * q + 2.0))


def collide_smooth_2d(nx, ny, v1x, v1y, v2x, v2y, cn):
    """Eqs. (1)-(2) with beta = -1 (eta = 0): only the normal relative velocity changes."""
    gn = (v1x - v2x) * nx + (v1y - v2y) * ny
    dx = cn * gn * nx
    dy = cn * gn * ny
    return v1x - dx, v1y - dy, v2x + dx, v2y + dy


def collide_2d(nx, ny, v1x, v1y, v2x, v2y, w1, w2, cn, eta, cw, a):
    """Eqs. (1)-(4) in 2D.  v_n = [(v1 - v2).n] n, v_t = v1 - v2 - v_n,
    v_r = -a (w1 + w2) z x n; the contact-point tangential velocity is g_t = v_t + v_r."""
    gx = v1x - v2x
    gy = v1y - v2y
    gn = gx * nx + gy * ny
    W = a * (w1 + w2)
    # v_r = -a W z x n = -a W (-ny, nx) = (a W ny, -a W nx)
    gtx = gx - gn * nx + W * ny
    gty = gy - gn * ny - W * nx
    dx = cn * gn * nx + eta * gtx          # Eq. (1): v1' = v1 - (1+r)/2 v_n - eta (v_t + v_r)
    dy = cn * gn * ny + eta * gty
    dw = cw * (nx * gty - ny * gtx)        # Eqs. (3), (4): w' = w + c_w [n x (v_t + v_r)]
    return v1x - dx, v1y - dy, v2x + dx, v2y + dy, w1 + dw, w2 + dw


def collide_smooth_3d(nx, ny, nz, v1x, v1y, v1z, v2x, v2y, v2z, cn):
    """Eqs. (1)-(2) with beta = -1 in 3D."""
    gn = (v1x - v2x) * nx + (v1y - v2y) * ny + (v1z - v2z) * nz
    dx = cn * gn * nx
    dy = cn * gn * ny
    dz = cn * gn * nz
    return v1x - dx, v1y - dy, v1z - dz, v2x + dx, v2y + dy, v2z + dz


def collide_3d(nx, ny, nz, v1x, v1y, v1z, v2x, v2y, v2z,
               w1x, w1y, w1z, w2x, w2y, w2z, cn, eta, cw, a):
    """Eqs. (1)-(4) in 3D, v_r = -a (w1 + w2) x n."""
    gx = v1x - v2x
    gy = v1y - v2y
    gz = v1z - v2z
    gn = gx * nx + gy * ny + gz * nz
    Wx = a * (w1x + w2x)
    Wy = a * (w1y + w2y)
    Wz = a * (w1z + w2z)
    # g_t = g - gn n - W x n
    gtx = gx - gn * nx - (Wy * nz - Wz * ny)
    gty = gy - gn * ny - (Wz * nx - Wx * nz)
    gtz = gz - gn * nz - (Wx * ny - Wy * nx)
    dx = cn * gn * nx + eta * gtx
    dy = cn * gn * ny + eta * gty
    dz = cn * gn * nz + eta * gtz
    dwx = cw * (ny * gtz - nz * gty)
    dwy = cw * (nz * gtx - nx * gtz)
    dwz = cw * (nx * gty - ny * gtx)
    return (v1x - dx, v1y - dy, v1z - dz, v2x + dx, v2y + dy, v2z + dz,
            w1x + dwx, w1y + dwy, w1z + dwz, w2x + dwx, w2y + dwy, w2z + dwz)


# ----------------------------------------------------------- Coulomb friction (Walton) --
def friction_coefficients(r, beta0, q, mu, a):
    """(c_n, eta0, c_w0, mu c_n, 1/(a q)) of the Coulomb friction law (Walton and Braun 1986):
    c_n, eta0 = q (1 + beta0)/(2q + 2) and c_w0 = (1 + beta0)/(a (2q + 2)) are those of
    :func:`collision_coefficients` at beta = beta0, computed by that very function (so that a
    sticking collision uses bitwise the constant-beta numbers); mu c_n = mu (1 + r)/2 is the
    largest tangential impulse per unit |g_n| that the Coulomb cone allows; 1/(a q) = c_w/eta
    for every beta (from the two formulas above), which gives c_w of a sliding collision."""
    cn, eta0, cw0 = collision_coefficients(r, beta0, q, a)
    return cn, eta0, cw0, mu * cn, 1.0 / (a * q)


#: below this |g_t| the squares of its components may have lost digits to underflow
SLIP_TINY = 2.0 ** -500
SLIP_SCALE = 2.0 ** 600


@register_jitable
def slip_2d(x, y):
    """|(x, y)| in elementary IEEE operations only (so that Python and numba agree bit for bit;
    ``math.hypot`` differs between them in the last bit): sqrt(x^2 + y^2), and where that is
    below 2^-500 the same computed on the components scaled by the exact power 2^600."""
    s = math.sqrt(x * x + y * y)
    if s < SLIP_TINY:
        xs = x * SLIP_SCALE
        ys = y * SLIP_SCALE
        s = math.sqrt(xs * xs + ys * ys) / SLIP_SCALE
    return s


@register_jitable
def slip_3d(x, y, z):
    """As :func:`slip_2d`, for three components."""
    s = math.sqrt(x * x + y * y + z * z)
    if s < SLIP_TINY:
        xs = x * SLIP_SCALE
        ys = y * SLIP_SCALE
        zs = z * SLIP_SCALE
        s = math.sqrt(xs * xs + ys * ys + zs * zs) / SLIP_SCALE
    return s


def collide_friction_2d(nx, ny, v1x, v1y, v2x, v2y, w1, w2, cn, eta0, cw0, mucn, cw_per_eta, a):
    """Eqs. (1)-(4) in 2D with Walton's Coulomb friction: the tangential restitution is

        beta = min(beta0, -1 + mu (1 + r) (1 + 1/q) |g_n| / |g_t|),

    g_n and g_t the normal and contact-point tangential relative velocities before the
    collision.  Derivation (impulse balance, m = 1): particle 1 receives the normal impulse
    -c_n g_n n, |J_n| = (1 + r)/2 |g_n|, and the tangential impulse -eta g_t, |J_t| = eta |g_t|
    with eta = q (1 + beta)/(2q + 2).  The contact sticks (beta = beta0) while
    eta0 |g_t| <= mu |J_n|; else it slides with |J_t| = mu |J_n|, i.e.

        eta = mu c_n |g_n| / |g_t|,   c_w = eta / (a q),

    which is the beta of the min above (1 + beta = 2 (1 + q) eta / q).  In the tests: a sliding
    contact has |J_t| = mu |J_n| up to round-off, a sticking one |J_t| <= mu |J_n|.

    Written so that every limit is exact: |g_t| is :func:`slip_2d` (a slip of 1e-200 whose
    square underflows is not taken for none); the test is ``eta0 |g_t| > mu c_n |g_n|`` (sliding), so
    g_t = 0 sticks (no division, nothing changes tangentially), mu = inf always sticks (also at
    g_n = 0, where inf * 0 = nan compares false) and then performs exactly the operations of
    :func:`collide_2d` with eta0, c_w0 (bit for bit the constant-beta law), and mu = 0 slides
    with eta = c_w = 0: the spins do not change (w + 0 = w).  Returns the six new values of
    :func:`collide_2d` and 1 if the contact slid, else 0."""
    gx = v1x - v2x
    gy = v1y - v2y
    gn = gx * nx + gy * ny
    W = a * (w1 + w2)
    gtx = gx - gn * nx + W * ny
    gty = gy - gn * ny - W * nx
    gt = slip_2d(gtx, gty)
    agn = abs(gn)
    eta = eta0
    cw = cw0
    slid = 0
    if eta0 * gt > mucn * agn:
        eta = mucn * agn / gt
        cw = eta * cw_per_eta
        slid = 1
    dx = cn * gn * nx + eta * gtx
    dy = cn * gn * ny + eta * gty
    dw = cw * (nx * gty - ny * gtx)
    return v1x - dx, v1y - dy, v2x + dx, v2y + dy, w1 + dw, w2 + dw, slid


def collide_friction_3d(nx, ny, nz, v1x, v1y, v1z, v2x, v2y, v2z,
                        w1x, w1y, w1z, w2x, w2y, w2z, cn, eta0, cw0, mucn, cw_per_eta, a):
    """As :func:`collide_friction_2d`, in 3D (the operations of :func:`collide_3d` with eta and
    c_w chosen as there).  Returns the twelve new values of :func:`collide_3d` and the flag."""
    gx = v1x - v2x
    gy = v1y - v2y
    gz = v1z - v2z
    gn = gx * nx + gy * ny + gz * nz
    Wx = a * (w1x + w2x)
    Wy = a * (w1y + w2y)
    Wz = a * (w1z + w2z)
    gtx = gx - gn * nx - (Wy * nz - Wz * ny)
    gty = gy - gn * ny - (Wz * nx - Wx * nz)
    gtz = gz - gn * nz - (Wx * ny - Wy * nx)
    gt = slip_3d(gtx, gty, gtz)
    agn = abs(gn)
    eta = eta0
    cw = cw0
    slid = 0
    if eta0 * gt > mucn * agn:
        eta = mucn * agn / gt
        cw = eta * cw_per_eta
        slid = 1
    dx = cn * gn * nx + eta * gtx
    dy = cn * gn * ny + eta * gty
    dz = cn * gn * nz + eta * gtz
    dwx = cw * (ny * gtz - nz * gty)
    dwy = cw * (nz * gtx - nx * gtz)
    dwz = cw * (nx * gty - ny * gtx)
    return (v1x - dx, v1y - dy, v1z - dz, v2x + dx, v2y + dy, v2z + dz,
            w1x + dwx, w1y + dwy, w1z + dwz, w2x + dwx, w2y + dwy, w2z + dwz, slid)


def collision_energy_change(gn2, gt2, r, beta, q):
    """The exact change of total kinetic energy in one collision (m = 1, reduced mass 1/2):

        dE = -(1/4)(1 - r^2) g_n^2 - q (1 - beta^2) / (4 (1 + q)) |g_t|^2,

    with g_n, g_t the normal and contact-point tangential relative velocities before the
    collision.  Derivation: the normal impulse changes g_n -> -r g_n at reduced mass 1/2; the
    tangential impulse J changes g_t by 2 J (1 + q)/q, so its effective mass is q/(2(1 + q))."""
    return -0.25 * (1.0 - r * r) * gn2 - q * (1.0 - beta * beta) / (4.0 * (1.0 + q)) * gt2


# ------------------------------------------------------------------------- contact times --
@register_jitable
def contact_root(tr, b, c, disc, skip_contact):
    """The contact time from t_ref, b = dr.dv, c = |dr|^2 - 1 and disc = b^2 - dv^2 c (see
    :func:`contact_time_2d`), in both dimensions.  Plain Python when called from Python; numba
    compiles it into the contact-time functions when it compiles those (register_jitable).
    The root for every pair, then selected: see contact_time_2d."""
    bb = b if b < 0.0 else -1.0
    dd = disc if disc > 0.0 else 0.0
    t = tr + c / (math.sqrt(dd) - bb)
    t = tr if c <= 0.0 else t
    receding_or_missing = (b >= 0.0) | (disc <= 0.0) | (skip_contact & (c < 0.5))
    return INF if receding_or_missing else t


def contact_time_2d(xi, yi, vxi, vyi, ti, xj, yj, vxj, vyj, tj, sx, sy, skip_contact):
    """Absolute time at which particles i and j (image shifted by (sx, sy)) touch, or inf.

    Canonical: both particles are taken to t_ref = max(ti, tj) from their own clocks (the
    delayed update of App. B), so the result depends only on the two particles' stored states
    and not on when it is asked.  The smaller root of |dr + dv t|^2 = 1 is computed as
    c / (-b + sqrt(b^2 - dv^2 c)), which has no cancellation.  A pair that is overlapping by
    round-off and approaching collides at t_ref.  ``skip_contact``: the pair's last collisions
    were with each other, so the image at which they touch (c < 1/2; any other image is more
    than a box length away) is receding in exact arithmetic and is not predicted again.

    Result: inf if receding (b = dr.dv >= 0), if the roots are not real (b^2 - dv^2 c <= 0) or
    if skip_contact applies; t_ref if overlapping (c = |dr|^2 - 1 <= 0); else the root.  The
    root is computed for every pair and then selected, with harmless stand-ins where it is not
    needed (nothing divides by zero or takes the root of a negative number), so the compiled
    code has no unpredictable branch per pair: 7 % of the fast engine's run time at 3D
    N = 10976, rho = 0.25 (measured).  The value is the one of early returns, bit for bit, NaN
    inputs included (they give NaN)."""
    tr = ti if ti > tj else tj
    dx = (xi + vxi * (tr - ti)) - (xj + vxj * (tr - tj)) + sx
    dy = (yi + vyi * (tr - ti)) - (yj + vyj * (tr - tj)) + sy
    dvx = vxi - vxj
    dvy = vyi - vyj
    b = dx * dvx + dy * dvy
    c = dx * dx + dy * dy - 1.0
    dv2 = dvx * dvx + dvy * dvy
    disc = b * b - dv2 * c
    return contact_root(tr, b, c, disc, skip_contact)


def contact_time_3d(xi, yi, zi, vxi, vyi, vzi, ti, xj, yj, zj, vxj, vyj, vzj, tj,
                    sx, sy, sz, skip_contact):
    """As :func:`contact_time_2d`, in 3D."""
    tr = ti if ti > tj else tj
    dx = (xi + vxi * (tr - ti)) - (xj + vxj * (tr - tj)) + sx
    dy = (yi + vyi * (tr - ti)) - (yj + vyj * (tr - tj)) + sy
    dz = (zi + vzi * (tr - ti)) - (zj + vzj * (tr - tj)) + sz
    dvx = vxi - vxj
    dvy = vyi - vyj
    dvz = vzi - vzj
    b = dx * dvx + dy * dvy + dz * dvz
    c = dx * dx + dy * dy + dz * dz - 1.0
    dv2 = dvx * dvx + dvy * dvy + dvz * dvz
    disc = b * b - dv2 * c
    return contact_root(tr, b, c, disc, skip_contact)


def advance(x, v, dt, L):
    """One coordinate of the delayed update, x + v dt, folded into [0, L)."""
    y = x + v * dt
    if y >= L:
        y -= L * math.floor(y / L)
        if y >= L:
            y = 0.0
    elif y < 0.0:
        y -= L * math.floor(y / L)
        if y >= L:
            y = 0.0
    return y


# ------------------------------------------------------------------------------ sums --
def sum_squares(a):
    """sum of the squares of an (N, k) array, row by row, as a plain left-to-right loop, so
    that every engine adds in one order."""
    s = 0.0
    for i in range(a.shape[0]):
        for d in range(a.shape[1]):
            s += a[i, d] * a[i, d]
    return s


def sum_fourth_of_norms(v):
    """sum over particles of |v_i|^4 (left to right)."""
    s = 0.0
    for i in range(v.shape[0]):
        w = 0.0
        for d in range(v.shape[1]):
            w += v[i, d] * v[i, d]
        s += w * w
    return s


def image_count(d, L):
    """The integer k (as a float) with d + k L the minimum image of a coordinate difference d."""
    return -math.floor(d / L + 0.5)


def image_shift(d, L):
    """The periodic shift k L that takes one coordinate difference d to the minimum image in
    [-L/2, L/2): image_count(d, L) * L."""
    return -math.floor(d / L + 0.5) * L


# --------------------------------------------------------- numpy mirrors of the kernels --
# The reference engine predicts particles against all others at once.  These functions
# perform, element by element, exactly the operations of contact_time_2d/3d and image_shift;
# tests/test_collision.py checks that they agree bit for bit with the scalar kernels.
def contact_times(pos_i, vel_i, t_i, pos, vel, clock, shift, skip_contact):
    """Vectorized contact_time_2d/3d of particle i against the rows of (pos, vel, clock).

    The arguments broadcast against each other over leading axes (the last axis of the
    positions and velocities is the component): one particle against all, as (D,), (N,) and
    (N, D) arrays, or K particles against all at once, as (K, 1, D) and (K, 1) against (N, D)
    and (N,), which gives (K, N) times.  Each element is the same sequence of operations either
    way, so the result is the same bit for bit."""
    import numpy as np

    tr = np.maximum(t_i, clock)
    d = (pos_i + vel_i * (tr - t_i)[..., None]) - (pos + vel * (tr - clock)[..., None]) + shift
    dv = vel_i - vel
    D = d.shape[-1]
    b = d[..., 0] * dv[..., 0] + d[..., 1] * dv[..., 1]
    c = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]
    dv2 = dv[..., 0] * dv[..., 0] + dv[..., 1] * dv[..., 1]
    if D == 3:
        b = b + d[..., 2] * dv[..., 2]
        c = c + d[..., 2] * d[..., 2]
        dv2 = dv2 + dv[..., 2] * dv[..., 2]
    c = c - 1.0
    disc = b * b - dv2 * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(c <= 0.0, tr, tr + c / (np.sqrt(np.maximum(disc, 0.0)) - b))
    ok = (b < 0.0) & ~(skip_contact & (c < 0.5)) & (disc > 0.0)
    return np.where(ok, t, INF), dv2


def image_shifts(d, L):
    """Vectorized image_shift."""
    import numpy as np

    return -np.floor(d / L + 0.5) * L
