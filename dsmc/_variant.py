"""The DSMC loop of one (dimension, rotation, collision law): a template module.

:func:`roughgas.dsmc.kernels.build` writes a copy of this file with the flags and the law below
set into the numba cache folder and imports it, so that each variant consists of module-level
functions that numba caches on disk.  The algorithm is described in :mod:`roughgas.dsmc.engine`.

State layout (arrays of :class:`roughgas.dsmc.engine.DSMCState`): v (N, D) velocities and w
(N, 1 or 3) spins in the scaled unit (physical = stored * 2**ints[EXP]) and count (N,), views
into one record per particle; sp (N,) float32 bounds S_i >= |v_i - V| (scaled, whole quanta);
rng = [main SplitMix64 state, trial counter, trial key, candidate counter, candidate key];
ints = [collisions, collisions since the start, EXP, pending i, pending j, drift removals,
sum_i S_i in quanta]; reals = [time of the last collision, time of the pending collision,
SMAX >= max_i S_i, V = (VX, VY, VZ) the reference velocity of the bounds], all in the scaled
unit but the times.
"""
import math

import numpy as np
from numba import njit

from roughgas.dsmc.kernels import (COLLISION_FUNCTIONS, C_SLIDING, FULL_EVERY, INF, LAW_COUNTS, LAW_NCOEF,
                                   NO_EVENTS, QUANTUM, REACHED_COLLISIONS, REACHED_TIME, _JIT, GOLDEN,
                                   LOW32, PAIRS_AHEAD, S32, TRIALS_AHEAD, lemire_local, mix, normal_2d,
                                   normal_3d, prefetch, splitmix, to_mid)

THREE_D = False  # @flag dimension == 3
ROT = False  # @flag rotation
LAW = "constant_restitution"  # @law
D = 3 if THREE_D else 2
collide = COLLISION_FUNCTIONS[LAW][(D, ROT)]
#: Coulomb friction: two more coefficients and the sliding flag (pruned by numba otherwise)
FRICTION_ARGS = LAW_NCOEF[LAW] == 5
COUNTED = LAW_COUNTS[LAW]
RADIUS = 0.5

NCOLL, NTOTAL, EXP, PI, PJ, BOOSTS, SSUM = 0, 1, 2, 3, 4, 5, 6
TIME, PEND_T, SMAX, VREF = 0, 1, 2, 3
RNG_MAIN, RNG_TRIAL, RNG_TKEY, RNG_PAIR, RNG_PKEY = 0, 1, 2, 3, 4
C_COLL = 0
#: the stored speed bound S_i >= |v_i - V|: float32(|v_i - V| (1 + 2^-20)) rounded up to a
#: multiple of QUANTUM.  The factor covers the round-off of |v_i - V| (a few 2^-53) and of the
#: float32 rounding (2^-24); every bound is then a whole number of quanta (exact in float32: a
#: bound below 2^-5 has fewer than 24 significant bits as a multiple of 2^-28, one at or above
#: it is a multiple of its own ulp >= 2^-28), so their sum ints[SSUM] is an exact integer, kept
#: exactly from collision to collision.  Every bound stays below about 4 (a collision that raises SMAX
#: to 4 or more triggers the full recomputation at once), so the sum stays below 2^30 N plus
#: the new bounds of one collision: far from 2^63 for N < 2^31.  A quantum is 2^-28 of the
#: scale (max |v| is about 1): slower particles get a bound above their speed, which costs
#: trials, not exactness.
SAFETY = 1.0 + 2.0 ** -20
PER_QUANTUM = 1.0 / QUANTUM
#: the trials' and the candidates' memory is prefetched TRIALS_AHEAD and PAIRS_AHEAD (kernels)
#: of them ahead; their draws, computed then, wait in a ring of as many slots each
#: (:func:`ring_draw`): slots [0, TRIALS_AHEAD) of the engine's scratch array ``ring`` for
#: the trials, the next PAIRS_AHEAD for the candidates
T_MASK = TRIALS_AHEAD - np.uint64(1)
P_MASK = PAIRS_AHEAD - np.uint64(1)
P_BASE = TRIALS_AHEAD
#: the running product of uniforms is turned into a logarithm below this (no underflow)
TINY = 2.0 ** -900


@njit(**_JIT)
def refresh(v, w, sp, ints, reals, full):
    """Every ``period`` collisions: the trials' bound SMAX = max_i S_i anew (the stored bounds S_i
    stay true bounds between collisions; SMAX only grows in between, so its staleness costs
    trials, not exactness): one pass over the small float32 array (:func:`bounds_max`).  When
    full is set (every FULL_EVERY-th time), or when the largest bound leaves [1/4, 4) (twice
    the scale window of the full one), the full recomputation :func:`refresh_full`."""
    if full:
        refresh_full(v, w, sp, ints, reals)
        return
    s = bounds_max(sp)
    if not (0.25 <= s < 4.0):
        refresh_full(v, w, sp, ints, reals)
        return
    reals[SMAX] = s


@njit(inline="always", **_JIT)
def bounds_max(sp):
    """max_i sp[i] of the bounds (float32, >= 0) as float64: the largest of their bit patterns
    read as int32, which order non-negative float32 numbers as their values do (a NaN, whose
    pattern lies above every finite one, comes out as NaN), converted back.  The compiler
    vectorizes an integer maximum; a float32 one, which must keep the order of NaN, it does
    not (one compare's latency per bound): 6.0 against 34 us for N = 10^5 (measured)."""
    bits = sp.view(np.int32)
    m = np.int32(0)
    for i in range(bits.shape[0]):
        m = max(m, bits[i])
    e = (m >> 23) & 0xFF        # the float32 of the bit pattern m >= 0
    f = m & 0x7FFFFF
    if e == 0xFF:
        return INF if f == 0 else math.nan
    if e == 0:
        return math.ldexp(np.float64(f), -149)
    return math.ldexp(np.float64(f | 0x800000), e - 150)


@njit(**_JIT)
def refresh_full(v, w, sp, ints, reals):
    """The exact rescaling by a power of two (x4 in |v|^2 per step) that brings max |v|^2 into
    [1/4, 4) (velocities, spins times 2^m, EXP minus m); then the reference velocity V = the
    mean velocity, the stored speed bounds S_i >= |v_i - V|, their maximum SMAX and their exact
    sum ints[SSUM] in quanta.  Any fixed V gives a true
    bound, |v_i - v_j| <= |v_i - V| + |v_j - V|; the mean keeps it tight when the gas has
    cooled so far that the centre-of-mass drift left by round-off is not small against the
    thermal speeds."""
    N = v.shape[0]
    m2 = 0.0
    for i in range(N):
        s = v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]
        if THREE_D:
            s += v[i, 2] * v[i, 2]
        if s > m2:
            m2 = s
    m = 0
    if m2 > 0.0 and math.isfinite(m2):
        while m2 < 0.25:
            m2 *= 4.0
            m += 1
        while m2 >= 4.0:
            m2 *= 0.25
            m -= 1
    if m != 0:
        f = math.ldexp(1.0, m)
        for i in range(N):
            for d in range(D):
                v[i, d] *= f
        if ROT:
            for i in range(w.shape[0]):
                for d in range(w.shape[1]):
                    w[i, d] *= f
        ints[EXP] -= m
    # the mean velocity in one pass over the records (each component summed in the order of i,
    # as three passes would)
    cx = 0.0
    cy = 0.0
    cz = 0.0
    for i in range(N):
        cx += v[i, 0]
        cy += v[i, 1]
        if THREE_D:
            cz += v[i, 2]
    reals[VREF] = cx / N
    reals[VREF + 1] = cy / N
    if THREE_D:
        reals[VREF + 2] = cz / N
    # the centre-of-mass drift is round-off (the quench leaves zero momentum up to it): once it
    # exceeds 2^-26 of the largest thermal speed, a Galilean boost removes it (the collision
    # rule depends on relative velocities only); else relative velocities would lose digits
    # when the gas has cooled by ~30 decades
    V2 = 0.0
    for d in range(D):
        V2 += reals[VREF + d] * reals[VREF + d]
    if V2 > 2.0 ** -52 * m2:
        for i in range(N):
            for d in range(D):
                v[i, d] -= reals[VREF + d]
        for d in range(D):
            reals[VREF + d] = 0.0
        ints[BOOSTS] += 1
    smax = 0
    total = 0
    for i in range(N):
        s = 0.0
        for d in range(D):
            x = v[i, d] - reals[VREF + d]
            s += x * x
        q = speed_bound(s)
        sp[i] = np.float32(q * QUANTUM)
        total += q
        if q > smax:
            smax = q
    reals[SMAX] = smax * QUANTUM
    ints[SSUM] = total


@njit(inline="always", **_JIT)
def speed_bound(s2):
    """The bound S >= sqrt(s2) stored for a particle with |v - V|^2 = s2, in quanta (see
    SAFETY): S = quanta * QUANTUM, exact in float32; one quantum at least for any s2 > 0 (a
    speed below float32's range would round to 0), none only for a particle at rest at V."""
    q = np.int64(math.ceil(np.float64(np.float32(math.sqrt(s2) * SAFETY)) * PER_QUANTUM))
    return max(q, np.int64(s2 > 0.0))


@njit(inline="always", **_JIT)
def rate_unit(ints, lam0, N):
    """The candidates' total rate per quantum of the sum of the bounds, physical:
    Lambda = rate_unit * ints[SSUM] (:func:`rate`)."""
    return (2.0 * lam0 / N) * math.ldexp(QUANTUM, ints[EXP])


@njit(inline="always", **_JIT)
def rate(ints, lam0, N, unit):
    """Lambda = (2 lam0 / N) QUANTUM ints[SSUM] 2^EXP, the candidates' total rate (physical),
    from unit = :func:`rate_unit`; where 2^EXP QUANTUM would be near the subnormal range (EXP
    below -900) the power of two is applied last, so that Lambda keeps its digits down to the
    end of float64's range (the same number: scaling by a power of two is exact)."""
    if ints[EXP] > -900:
        return unit * np.float64(ints[SSUM])
    return math.ldexp((2.0 * lam0 / N) * QUANTUM * np.float64(ints[SSUM]), ints[EXP])


@njit(inline="always", **_JIT)
def ring_draw(ring, slot, key, c, ahead, n, sp, v):
    """Output c + 1 of the SplitMix64 stream started at key (the draw of trial or candidate c),
    taken from ring[slot], where it was put ``ahead`` draws before; in its place the draw of
    c + ahead, with the memory of its particle (the bound and the record of the particle of its
    high 32 bits, by the fast path of Lemire's method) prefetched.  Each draw is computed once
    (computing it twice, for the prefetch and for the use, cost 1/1.07 of the rate in 3D and
    1/1.10 in 2D for the trials, 1/1.03 to 1/1.06 for the candidates at N = 10^5 and 10^6:
    measured, paired, the same collisions)."""
    z = ring[slot]
    za = mix(key + (c + ahead + np.uint64(1)) * GOLDEN)
    ring[slot] = za
    ia = np.int64(((za >> S32) * n) >> S32)
    prefetch(sp, ia)
    prefetch(v, ia)
    return z


@njit(inline="always", **_JIT)
def fill_ring(rng, ring):
    """The draws of the next TRIALS_AHEAD trials and PAIRS_AHEAD candidates from the counters of
    the state, trial t in slot t mod TRIALS_AHEAD, candidate c in P_BASE + c mod PAIRS_AHEAD
    (at the start of each call: the ring is scratch, not state)."""
    tc = rng[RNG_TRIAL]
    for k in range(TRIALS_AHEAD):
        c = tc + np.uint64(k)
        ring[c & T_MASK] = mix(rng[RNG_TKEY] + (c + np.uint64(1)) * GOLDEN)
    pc = rng[RNG_PAIR]
    for k in range(PAIRS_AHEAD):
        c = pc + np.uint64(k)
        ring[P_BASE + (c & P_MASK)] = mix(rng[RNG_PKEY] + (c + np.uint64(1)) * GOLDEN)


@njit(inline="always", **_JIT)
def schedule(v, w, sp, count, rng, ints, reals, lam0, thr_n, ring):
    """:func:`schedule_at` with the rate computed here (the engine's own call)."""
    lam = rate(ints, lam0, v.shape[0], rate_unit(ints, lam0, v.shape[0]))
    fill_ring(rng, ring)
    schedule_at(v, w, sp, count, rng, ints, reals, lam, thr_n, ring)


@njit(inline="always", **_JIT)
def schedule_at(v, w, sp, count, rng, ints, reals, lam, thr_n, ring):
    """The next accepted candidate after the collision at reals[TIME].  Candidate pairs
    {i, j} come at the rate k (S_i + S_j) each (k = 2 lam0 / (N (N - 1))), in all
    Lambda = k (N - 1) sum_i S_i = lam, and are accepted with probability |g| / (S_i + S_j)
    (S_i + S_j >= |v_i - V| + |v_j - V| >= |g|): each pair collides at the rate k |g|.  A
    candidate is drawn as i with probability S_i / sum S (trials: i uniform, kept with
    probability S_i / SMAX, SMAX >= every S_i) and j uniform among the N - 1 others, which
    gives {i, j} the probability (S_i + S_j) / ((N - 1) sum S); an accepted pair is put in
    a random order (a bit of the second stage's draw), so that each ordered pair has the
    probability |g_ij| / sum |g|.  Trial t is a function of its counter and key only (i from
    the high, its uniform from the low 32 bits of output t + 1 of the trial stream), and so is
    candidate c (j from the high, its waiting-time uniform from the low 32 bits of output
    c + 1 of the candidate stream: :func:`ring_draw`): their memory (S and the packed record) is prefetched
    TRIALS_AHEAD trials and PAIRS_AHEAD candidates before.  (A 32-bit uniform moves an
    acceptance probability by at most 2^-33 and cuts the Exp(1) tail at 22.9, where its
    probability is 1e-10: beyond any statistic.)  The waiting time to the accepted
    one is the sum of one Exp(1) per candidate over lam, computed as -log of the product of
    the uniforms.  The main stream gives the second stage's uniform and every redraw (of
    Lemire's method, or of j = i).  Inlined into :func:`run`; the engine calls
    :func:`schedule`."""
    N = v.shape[0]
    smax = reals[SMAX]
    if not (lam > 0.0) or not math.isfinite(lam):
        reals[PEND_T] = INF
        ints[PI] = -1
        ints[PJ] = -1
        return
    prod = 1.0
    acc = 0.0
    n = np.uint64(N)
    tn = np.uint64(thr_n)
    st = rng[RNG_MAIN]          # the generators' states in registers for the loop
    tc = rng[RNG_TRIAL]
    tkey = rng[RNG_TKEY]
    pc = rng[RNG_PAIR]
    pkey = rng[RNG_PKEY]
    while True:
        # i with probability S_i / sum S
        while True:
            z = ring_draw(ring, tc & T_MASK, tkey, tc, TRIALS_AHEAD, n, sp, v)
            tc += np.uint64(1)
            st, i = lemire_local(z >> S32, n, tn, st)
            if (np.float64(z & LOW32) + 0.5) * (2.0 ** -32) * smax < np.float64(sp[i]):
                break
        # its partner j, uniform among the others, and the candidate's waiting-time uniform
        z = ring_draw(ring, P_BASE + (pc & P_MASK), pkey, pc, PAIRS_AHEAD, n, sp, v)
        pc += np.uint64(1)
        st, j = lemire_local(z >> S32, n, tn, st)
        while j == i:
            st, z2 = splitmix(st)
            st, j = lemire_local(z2 >> S32, n, tn, st)
        prod *= (np.float64(z & LOW32) + 0.5) * (2.0 ** -32)
        if prod < TINY:
            acc -= math.log(prod)
            prod = 1.0
        sij = np.float64(sp[i]) + np.float64(sp[j])
        st, z = splitmix(st)
        u = to_mid(z) * sij
        gx = v[i, 0] - v[j, 0]
        gy = v[i, 1] - v[j, 1]
        g2 = gx * gx + gy * gy
        if THREE_D:
            gz = v[i, 2] - v[j, 2]
            g2 += gz * gz
        if u * u < g2:
            if z & np.uint64(1):
                i, j = j, i
            break
    rng[RNG_MAIN] = st
    rng[RNG_TRIAL] = tc
    rng[RNG_PAIR] = pc
    acc -= math.log(prod)
    reals[PEND_T] = reals[TIME] + acc / lam
    ints[PI] = i
    ints[PJ] = j


@njit(**_JIT)
def run(t_limit, max_coll, v, w, sp, count, rng, ints, reals, counters, coef, lam0, period,
        thr_n, ring):
    """Carry out the pending collisions with time < t_limit until ints[NCOLL] reaches
    max_coll; returns the status of the engine interface."""
    cn = coef[0]
    eta = coef[1]
    cw = coef[2]
    mucn = coef[3] if FRICTION_ARGS else 0.0
    cwe = coef[4] if FRICTION_ARGS else 0.0
    rx = reals[VREF]
    ry = reals[VREF + 1]
    rz = reals[VREF + 2]
    # collisions to the next refresh (at every multiple of period of ints[NTOTAL]: a function
    # of the state, so chunks and resumes change nothing); a countdown, not a division per collision
    left = period - ints[NTOTAL] % period
    unit = rate_unit(ints, lam0, v.shape[0])
    lam = rate(ints, lam0, v.shape[0], unit)
    fill_ring(rng, ring)
    while True:
        t = reals[PEND_T]
        if t == INF:
            return NO_EVENTS
        if not (t < t_limit):
            return REACHED_TIME
        i = ints[PI]
        j = ints[PJ]
        gx = v[i, 0] - v[j, 0]
        gy = v[i, 1] - v[j, 1]
        if THREE_D:
            gz = v[i, 2] - v[j, 2]
            g = math.sqrt(gx * gx + gy * gy + gz * gz)
            nx, ny, nz = normal_3d(rng, gx, gy, gz, g)
            if ROT:
                if FRICTION_ARGS:
                    o = collide(nx, ny, nz, v[i, 0], v[i, 1], v[i, 2], v[j, 0], v[j, 1],
                                v[j, 2], w[i, 0], w[i, 1], w[i, 2], w[j, 0], w[j, 1], w[j, 2],
                                cn, eta, cw, mucn, cwe, RADIUS)
                else:
                    o = collide(nx, ny, nz, v[i, 0], v[i, 1], v[i, 2], v[j, 0], v[j, 1],
                                v[j, 2], w[i, 0], w[i, 1], w[i, 2], w[j, 0], w[j, 1], w[j, 2],
                                cn, eta, cw, RADIUS)
                if COUNTED:
                    counters[C_SLIDING] += o[12]
                w[i, 0], w[i, 1], w[i, 2] = o[6], o[7], o[8]
                w[j, 0], w[j, 1], w[j, 2] = o[9], o[10], o[11]
            else:
                o = collide(nx, ny, nz, v[i, 0], v[i, 1], v[i, 2], v[j, 0], v[j, 1], v[j, 2], cn)
            v[i, 0], v[i, 1], v[i, 2] = o[0], o[1], o[2]
            v[j, 0], v[j, 1], v[j, 2] = o[3], o[4], o[5]
            s1 = (o[0] - rx) ** 2 + (o[1] - ry) ** 2 + (o[2] - rz) ** 2
            s2 = (o[3] - rx) ** 2 + (o[4] - ry) ** 2 + (o[5] - rz) ** 2
        else:
            g = math.sqrt(gx * gx + gy * gy)
            nx, ny = normal_2d(rng, gx, gy, g)
            if ROT:
                if FRICTION_ARGS:
                    o = collide(nx, ny, v[i, 0], v[i, 1], v[j, 0], v[j, 1], w[i, 0], w[j, 0],
                                cn, eta, cw, mucn, cwe, RADIUS)
                else:
                    o = collide(nx, ny, v[i, 0], v[i, 1], v[j, 0], v[j, 1], w[i, 0], w[j, 0],
                                cn, eta, cw, RADIUS)
                if COUNTED:
                    counters[C_SLIDING] += o[6]
                w[i, 0] = o[4]
                w[j, 0] = o[5]
            else:
                o = collide(nx, ny, v[i, 0], v[i, 1], v[j, 0], v[j, 1], cn)
            v[i, 0], v[i, 1] = o[0], o[1]
            v[j, 0], v[j, 1] = o[2], o[3]
            s1 = (o[0] - rx) ** 2 + (o[1] - ry) ** 2
            s2 = (o[2] - rx) ** 2 + (o[3] - ry) ** 2
        # the speed bounds of the pair and their exact sum; a collision can raise one speed:
        # SMAX follows at once (and the scale, if it leaves the window)
        q1 = speed_bound(s1)
        q2 = speed_bound(s2)
        ints[SSUM] += (q1 - np.int64(np.float64(sp[i]) * PER_QUANTUM)
                       + q2 - np.int64(np.float64(sp[j]) * PER_QUANTUM))
        b1 = np.float32(q1 * QUANTUM)
        b2 = np.float32(q2 * QUANTUM)
        sp[i] = b1
        sp[j] = b2
        if b1 > reals[SMAX] or b2 > reals[SMAX]:
            reals[SMAX] = max(reals[SMAX], np.float64(b1), np.float64(b2))
            if reals[SMAX] >= 4.0:
                refresh_full(v, w, sp, ints, reals)
                rx = reals[VREF]
                ry = reals[VREF + 1]
                rz = reals[VREF + 2]
                unit = rate_unit(ints, lam0, v.shape[0])
        lam = rate(ints, lam0, v.shape[0], unit)
        reals[TIME] = t
        ints[NCOLL] += 1
        ints[NTOTAL] += 1
        counters[C_COLL] += 1
        count[i] += 1
        count[j] += 1
        left -= 1
        if left == 0:
            left = period
            refresh(v, w, sp, ints, reals, (ints[NTOTAL] // period) % FULL_EVERY == 0)
            rx = reals[VREF]
            ry = reals[VREF + 1]
            rz = reals[VREF + 2]
            unit = rate_unit(ints, lam0, v.shape[0])
            lam = rate(ints, lam0, v.shape[0], unit)
        schedule_at(v, w, sp, count, rng, ints, reals, lam, thr_n, ring)
        if ints[NCOLL] >= max_coll:
            return REACHED_COLLISIONS
