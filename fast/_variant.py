"""The event loop of one effect set: a template module.

:func:`roughgas.fast.kernels.build` writes a copy of this file, with the four flags and the
collision law below set, into the numba cache folder and imports it, so that each variant consists of module-level functions that
numba caches on disk (closures over other compiled functions are recompiled in every process).
Everything else -- the physics, the event tree -- lives in :mod:`roughgas.fast.kernels` and is imported here;
the collision functions are those of the law (:mod:`roughgas.core.collision`).
"""
import math

import numpy as np
from numba import njit

from roughgas.fast.kernels import (COLLISION_FUNCTIONS, INF, KIND_COLLISION, KIND_HORIZON,
                                   REACHED_TIME, REACHED_COLLISIONS, NO_EVENTS, C_COLL, C_CROSS,
                                   C_HORIZON, C_RESCAN, C_CLAMP, C_TC, C_SLIDING, LAW_COUNTS,
                                   LAW_NCOEF, _JIT, advance, R, XO, VO, CO, IR,
                                   contact_time_2d, contact_time_3d, image_count, image_shift,
                                   ARITY, LOG_ARITY, TREE_ROOT, tree_build, tree_leaf_base,
                                   tree_update)
from roughgas.core.jit import prefetch

THREE_D = False  # @flag dimension == 3
ROT = False  # @flag rotation
TC = False  # @flag t_c model
ALL = False  # @flag all pairs (boxes shorter than three cells)
LAW = "constant_restitution"  # @law
D = 3 if THREE_D else 2
collide_2d, collide_3d, collide_smooth_2d, collide_smooth_3d = COLLISION_FUNCTIONS[LAW]
#: the law's rough functions take mu c_n and 1/(a q) after (c_n, eta, c_w) and return the
#: sliding flag last (Coulomb friction); False compiles none of it (numba prunes the branches)
FRICTION_ARGS = LAW_NCOEF[LAW] == 5
COUNTED = LAW_COUNTS[LAW]
#: from this N on (well past the L2; the threshold as measured), a scan prefetches the first
#: particle of each cell, an event its tree path and the runner-up's records, and then what the
#: runner-up's event reads first (measured: README)
PREFETCH_N = 32768
#: an event's prefetch of a tree path stops below this position (the nodes above, the root's
#: first levels, stay cached; the value as measured)
PATH_TOP = 64



@njit(inline="always", **_JIT)
def neighbour_cell(c, o, nside):
    """Cell coordinate c + o folded into [0, nside), and the image count of the fold: +1 when the
    neighbour lies across the lower boundary (its particles shifted by -L), -1 across the upper."""
    n = c + o
    if n < 0:
        return n + nside, 1
    if n >= nside:
        return n - nside, -1
    return n, 0


@njit(inline="always", **_JIT)
def pair_time(si, i, j, kx, ky, kz, rec, partner, L):
    """Contact time of i (its state si, read once per scan: x, v, clock, partner) and j at
    the image shift (kx, ky, kz) L; j's x, v and clock are one record of rec (one cache line)."""
    skip = si[7] == j and partner[j] == i
    b = j * R
    if THREE_D:
        return contact_time_3d(si[0], si[1], si[2], si[3], si[4], si[5], si[6],
                               rec[b + XO], rec[b + XO + 1], rec[b + XO + 2], rec[b + VO],
                               rec[b + VO + 1], rec[b + VO + 2], rec[b + CO],
                               kx * L, ky * L, kz * L, skip)
    return contact_time_2d(si[0], si[1], si[3], si[4], si[6],
                           rec[b + XO], rec[b + XO + 1], rec[b + VO], rec[b + VO + 1],
                           rec[b + CO], kx * L, ky * L, skip)


@njit(inline="always", **_JIT)
def scan_chain(j, i, si, ix, iy, iz, wx, wy, wz, tbest, jbest, rec, partner, img, nxt, L):
    """The particles of one cell's list from j on: the running best (time, partner)."""
    while j >= 0:
        if j != i:
            kx = float(img[j * IR] - ix + wx)
            ky = float(img[j * IR + 1] - iy + wy)
            kz = float(img[j * IR + 2] - iz + wz) if THREE_D else 0.0
            t = pair_time(si, i, j, kx, ky, kz, rec, partner, L)
            better = (t < tbest) | ((t == tbest) & (j < jbest))
            tbest = t if better else tbest
            jbest = j if better else jbest
        j = int(nxt[j])
    return tbest, jbest


@njit(inline="always", **_JIT)
def prefetch_first(j, i, rec, img):
    """Large N: the records (x, v, clock; image counters) of j, the first particle of a cell to
    scan, prefetched (an empty cell, j < 0, prefetches i's own, already cached)."""
    j = j if j >= 0 else i
    prefetch(rec, j * R)
    prefetch(img, j * IR)


@njit(**_JIT)
def scan(i, now, slab_dim, slab_sign, rec, partner, img, cell, head, nxt, nside, L, N):
    """Earliest event of particle i: (time, partner, kind).  slab_dim < 0: all neighbour
    cells; otherwise only the cells on side slab_sign of dimension slab_dim (a crossing)."""
    tbest = INF
    jbest = -1
    kbest = KIND_COLLISION
    # particle i's state, read once (the compiler reloaded it for every neighbour: 6 %)
    bi = i * R
    si = (rec[bi + XO], rec[bi + XO + 1], rec[bi + XO + 2] if THREE_D else 0.0, rec[bi + VO],
          rec[bi + VO + 1], rec[bi + VO + 2] if THREE_D else 0.0, rec[bi + CO], partner[i])
    if ALL:
        for j in range(N):
            if j == i:
                continue
            bj = j * R
            kxf = image_count((rec[bi + XO] + rec[bi + VO] * (now - rec[bi + CO])) -
                              (rec[bj + XO] + rec[bj + VO] * (now - rec[bj + CO])), L)
            kyf = image_count((rec[bi + XO + 1] + rec[bi + VO + 1] * (now - rec[bi + CO])) -
                              (rec[bj + XO + 1] + rec[bj + VO + 1] * (now - rec[bj + CO])), L)
            kzf = 0.0
            if THREE_D:
                kzf = image_count((rec[bi + XO + 2] + rec[bi + VO + 2] * (now - rec[bi + CO])) -
                                  (rec[bj + XO + 2] + rec[bj + VO + 2] * (now - rec[bj + CO])), L)
            t = pair_time(si, i, j, kxf, kyf, kzf, rec, partner, L)
            dvx = rec[bi + VO] - rec[bj + VO]
            dvy = rec[bi + VO + 1] - rec[bj + VO + 1]
            dv2 = dvx * dvx + dvy * dvy
            if THREE_D:
                dvz = rec[bi + VO + 2] - rec[bj + VO + 2]
                dv2 = dv2 + dvz * dvz
            h = now + (0.5 * L - 1.0) / math.sqrt(dv2) if dv2 > 0.0 else INF
            kind = KIND_COLLISION
            if not (t <= h):
                t = h
                kind = KIND_HORIZON
            if t < tbest or (t == tbest and j < jbest):
                tbest, jbest, kbest = t, j, kind
        return tbest, jbest, kbest
    cx = cell[0, i]
    cy = cell[1, i]
    cz = cell[2, i] if THREE_D else 0
    ix = img[i * IR]
    iy = img[i * IR + 1]
    iz = img[i * IR + 2] if THREE_D else 0
    # 3D, a cell away from the box's faces (the most, (1 - 2 / nside)^3): no fold, the cells
    # to scan at fixed offsets of its index, in loops of fixed length (the general loops
    # below cost about as much as the candidates; in 2D, with 9 cells, this path was mixed,
    # 0.96 to 1.02: measured, README "Performance")
    if THREE_D and ((cx >= 1) & (cx <= nside - 2) & (cy >= 1) & (cy <= nside - 2) &
                    (cz >= 1) & (cz <= nside - 2)):
        c = (cz * nside + cy) * nside + cx
        if slab_dim < 0:
            if N >= PREFETCH_N:
                for oz in range(-1, 2):
                    for oy in range(-1, 2):
                        base = c + (oz * nside + oy) * nside
                        for ox in range(-1, 2):
                            prefetch_first(head[base + ox], i, rec, img)
            for oz in range(-1, 2):
                for oy in range(-1, 2):
                    base = c + (oz * nside + oy) * nside
                    for ox in range(-1, 2):
                        tbest, jbest = scan_chain(head[base + ox], i, si, ix, iy, iz, 0, 0, 0,
                                                  tbest, jbest, rec, partner, img, nxt, L)
        else:
            sd = 1 if slab_dim == 0 else (nside if slab_dim == 1 else nside * nside)
            sa = nside if slab_dim == 0 else 1
            sb = nside * nside if slab_dim != 2 else nside
            base = c + slab_sign * sd
            if N >= PREFETCH_N:
                for oa in range(-1, 2):
                    for ob in range(-1, 2):
                        prefetch_first(head[base + oa * sa + ob * sb], i, rec, img)
            for oa in range(-1, 2):
                for ob in range(-1, 2):
                    tbest, jbest = scan_chain(head[base + oa * sa + ob * sb], i, si, ix, iy, iz,
                                              0, 0, 0, tbest, jbest, rec, partner, img, nxt, L)
        return tbest, jbest, kbest
    # the offsets of the cells to scan in each dimension: all three, or the one slab side
    lx = slab_sign if slab_dim == 0 else -1
    hx = slab_sign if slab_dim == 0 else 1
    ly = slab_sign if slab_dim == 1 else -1
    hy = slab_sign if slab_dim == 1 else 1
    lz = (slab_sign if slab_dim == 2 else -1) if THREE_D else 0
    hz = (slab_sign if slab_dim == 2 else 1) if THREE_D else 0
    # large N (the records no longer fit the cache): first the first particle of every cell
    # to scan, prefetched (its record and image counters), so that the loop below waits for
    # these loads together, not one after the other behind a branch on the cell being empty
    if N >= PREFETCH_N:
        for oz in range(lz, hz + 1):
            nz, wz = neighbour_cell(cz, oz, nside) if THREE_D else (0, 0)
            for oy in range(ly, hy + 1):
                ny, wy = neighbour_cell(cy, oy, nside)
                row = (nz * nside + ny) * nside if THREE_D else ny * nside
                for ox in range(lx, hx + 1):
                    nx, wx = neighbour_cell(cx, ox, nside)
                    prefetch_first(head[row + nx], i, rec, img)
    # x innermost: the head entries of one row of cells are adjacent in memory
    for oz in range(lz, hz + 1):
        nz, wz = neighbour_cell(cz, oz, nside) if THREE_D else (0, 0)
        for oy in range(ly, hy + 1):
            ny, wy = neighbour_cell(cy, oy, nside)
            row = (nz * nside + ny) * nside if THREE_D else ny * nside
            for ox in range(lx, hx + 1):
                nx, wx = neighbour_cell(cx, ox, nside)
                tbest, jbest = scan_chain(head[row + nx], i, si, ix, iy, iz, wx, wy, wz, tbest,
                                          jbest, rec, partner, img, nxt, L)
    return tbest, jbest, kbest

@njit(**_JIT)
def crossing(i, now, rec, img, cell, w, L):
    """Time and code (2 d + (v > 0)) of particle i leaving its cell."""
    tbest = INF
    code = -1
    b = i * R
    for d in range(D):
        vd = rec[b + VO + d]
        if vd > 0.0:
            t = rec[b + CO] + ((cell[d, i] + 1) * w + img[i * IR + d] * L - rec[b + XO + d]) / vd
            c = 2 * d + 1
        elif vd < 0.0:
            t = rec[b + CO] + (cell[d, i] * w + img[i * IR + d] * L - rec[b + XO + d]) / vd
            c = 2 * d
        else:
            continue
        if t < tbest:
            tbest, code = t, c
    if tbest < now:
        tbest = now
    return tbest, code

@njit(**_JIT)
def predict(i, now, slab_dim, slab_sign, full, with_crossing, rec, partner, img,
            cell, head, nxt, nside, w, L, N, ev, tpair, ppair, cpair, kpair, tcross, ccross):
    """Particle i's earliest pair event: after a full scan, the scan's result; after a slab
    scan (a crossing), the slab's best if it comes before the one i has (same tie rule as the
    scan: the lower partner index).  If asked (after a collision, at the start), also its next
    cell crossing.  The caller updates the event tree."""
    t, j, kind = scan(i, now, slab_dim, slab_sign, rec, partner, img, cell, head,
                      nxt, nside, L, N)
    if full or (j >= 0 and (t < tpair[i] or (t == tpair[i] and j < ppair[i]))):
        tpair[i] = t
        ppair[i] = j
        kpair[i] = kind
        cpair[i] = ev[j] if j >= 0 else 0
    if with_crossing and not ALL:
        tc_, code = crossing(i, now, rec, img, cell, w, L)
        tcross[i] = tc_
        ccross[i] = code

@njit(**_JIT)
def collide_pair(i, j, t, rec, spin, partner, last, img, cell, w, L, coef, tc, cnt):
    bi = i * R
    bj = j * R
    xi0 = advance(rec[bi + XO], rec[bi + VO], t - rec[bi + CO], L)
    xi1 = advance(rec[bi + XO + 1], rec[bi + VO + 1], t - rec[bi + CO], L)
    xj0 = advance(rec[bj + XO], rec[bj + VO], t - rec[bj + CO], L)
    xj1 = advance(rec[bj + XO + 1], rec[bj + VO + 1], t - rec[bj + CO], L)
    d0 = xi0 - xj0
    d1 = xi1 - xj1
    d0 = d0 + image_shift(d0, L)
    d1 = d1 + image_shift(d1, L)
    norm2 = d0 * d0 + d1 * d1
    xi2 = 0.0
    xj2 = 0.0
    d2 = 0.0
    if THREE_D:
        xi2 = advance(rec[bi + XO + 2], rec[bi + VO + 2], t - rec[bi + CO], L)
        xj2 = advance(rec[bj + XO + 2], rec[bj + VO + 2], t - rec[bj + CO], L)
        d2 = xi2 - xj2
        d2 = d2 + image_shift(d2, L)
        norm2 = norm2 + d2 * d2
    norm = math.sqrt(norm2)
    n0 = d0 / norm
    n1 = d1 / norm
    n2 = d2 / norm
    k = 0
    if TC:
        # t - last, exact for close times, not last > t - tc: at t ~ 1e14 t - tc rounds to t
        if t - last[i] < tc or t - last[j] < tc:
            k = 1
            cnt[C_TC] += 1
    cn, eta, cw = coef[k, 0], coef[k, 1], coef[k, 2]
    vi0, vi1, vj0, vj1 = rec[bi + VO], rec[bi + VO + 1], rec[bj + VO], rec[bj + VO + 1]
    if THREE_D:
        vi2, vj2 = rec[bi + VO + 2], rec[bj + VO + 2]
        if ROT:
            if FRICTION_ARGS:
                o = collide_3d(n0, n1, n2, vi0, vi1, vi2, vj0, vj1, vj2,
                               spin[0, i], spin[1, i], spin[2, i], spin[0, j],
                               spin[1, j], spin[2, j], cn, eta, cw, coef[k, 3], coef[k, 4], 0.5)
            else:
                o = collide_3d(n0, n1, n2, vi0, vi1, vi2, vj0, vj1, vj2,
                               spin[0, i], spin[1, i], spin[2, i], spin[0, j],
                               spin[1, j], spin[2, j], cn, eta, cw, 0.5)
            if COUNTED:
                cnt[C_SLIDING] += o[12]
            spin[0, i], spin[1, i], spin[2, i] = o[6], o[7], o[8]
            spin[0, j], spin[1, j], spin[2, j] = o[9], o[10], o[11]
        else:
            o = collide_smooth_3d(n0, n1, n2, vi0, vi1, vi2, vj0, vj1, vj2, cn)
        rec[bi + VO], rec[bi + VO + 1], rec[bi + VO + 2] = o[0], o[1], o[2]
        rec[bj + VO], rec[bj + VO + 1], rec[bj + VO + 2] = o[3], o[4], o[5]
        rec[bi + XO + 2] = xi2
        rec[bj + XO + 2] = xj2
    else:
        if ROT:
            if FRICTION_ARGS:
                o2 = collide_2d(n0, n1, vi0, vi1, vj0, vj1, spin[0, i],
                                spin[0, j], cn, eta, cw, coef[k, 3], coef[k, 4], 0.5)
            else:
                o2 = collide_2d(n0, n1, vi0, vi1, vj0, vj1, spin[0, i],
                                spin[0, j], cn, eta, cw, 0.5)
            if COUNTED:
                cnt[C_SLIDING] += o2[6]
            rec[bi + VO], rec[bi + VO + 1], rec[bj + VO], rec[bj + VO + 1] = o2[0], o2[1], o2[2], o2[3]
            spin[0, i], spin[0, j] = o2[4], o2[5]
        else:
            o3 = collide_smooth_2d(n0, n1, vi0, vi1, vj0, vj1, cn)
            rec[bi + VO], rec[bi + VO + 1], rec[bj + VO], rec[bj + VO + 1] = o3[0], o3[1], o3[2], o3[3]
    rec[bi + XO] = xi0
    rec[bi + XO + 1] = xi1
    rec[bj + XO] = xj0
    rec[bj + XO + 1] = xj1
    rec[bi + CO] = t
    rec[bj + CO] = t
    partner[i] = j
    partner[j] = i
    if TC:
        last[i] = t
        last[j] = t
    if not ALL:
        for p in (i, j):
            for d in range(D):  # image counter consistent with the cell bookkeeping
                img[p * IR + d] = int(math.floor((rec[p * R + XO + d] - (cell[d, p] + 0.5) * w) / L + 0.5))

@njit(**_JIT)
def move_cell(i, code, img, cell, head, nxt, prv, nside):
    d = code >> 1
    up = code & 1
    c_old = (cell[2, i] * nside + cell[1, i]) * nside + cell[0, i] if THREE_D else \
        cell[1, i] * nside + cell[0, i]
    # unlink
    n_i = int(nxt[i])
    if prv[i] >= 0:
        nxt[prv[i]] = n_i
    else:
        head[c_old] = n_i
    if n_i >= 0:
        prv[n_i] = prv[i]
    if up:
        cell[d, i] += 1
        if cell[d, i] >= nside:
            cell[d, i] = 0
            img[i * IR + d] += 1
    else:
        cell[d, i] -= 1
        if cell[d, i] < 0:
            cell[d, i] = nside - 1
            img[i * IR + d] -= 1
    c_new = (cell[2, i] * nside + cell[1, i]) * nside + cell[0, i] if THREE_D else \
        cell[1, i] * nside + cell[0, i]
    prv[i] = -1
    nxt[i] = head[c_new]
    if head[c_new] >= 0:
        prv[head[c_new]] = i
    head[c_new] = i
    return d, 1 if up else -1

@njit(inline="always", **_JIT)
def prefetch_path(i, tt, tw, N):
    """Large N: the nodes that the update of particle i's leaf will read (each level's group of
    ARITY children, down to position PATH_TOP: the upper ones stay cached), prefetched before
    the work that precedes the update, so that their loads overlap it."""
    if N >= PREFETCH_N:
        k = tree_leaf_base(N) + i
        while k >= PATH_TOP:
            g = k & ~(ARITY - 1)
            prefetch(tt, g)
            prefetch(tw, g)
            k = (k >> LOG_ARITY) + (ARITY - 2)


@njit(inline="always", **_JIT)
def prefetch_runner_up(a, tt, tw, tpair, rec, img, N):
    """Large N: the records of the particle most likely to hold the next event, prefetched, so
    that their loads (from memory, at this N) overlap the work of this event.  After the event
    of particle a only a's events (and its partner's) change, so the next event is a's, its
    partner's or the runner-up's: the best of the siblings along a's leaf path, found by time
    alone (a hint: ties need not be ordered).  At a collision that is mostly the partner (its
    leaf holds the same pair event), whose records the collision reads at once.  Its event
    record, its x, v and clock, its int32 record (image counters, cell, collision counter) and
    its tree path; returns it (measured: README, "Performance")."""
    q = tree_leaf_base(N) + a
    best = INF
    pos = TREE_ROOT
    while q > TREE_ROOT:
        for j in range(1, ARITY):
            tj = tt[q ^ j]
            b = tj < best
            best = tj if b else best
            pos = (q ^ j) if b else pos
        q = (q >> LOG_ARITY) + (ARITY - 2)
    r = tw[pos]
    prefetch(tpair, r)
    prefetch(rec, r * R)
    prefetch(img, r * IR)
    prefetch_path(r, tt, tw, N)
    return r


@njit(inline="always", **_JIT)
def wrapped_cell(x, y, z, nside):
    """The index of the cell at coordinates (x, y, z), each folded into [0, nside) (z = 0 in 2D)."""
    x = (x + nside) % nside
    y = (y + nside) % nside
    if THREE_D:
        return (((z + nside) % nside) * nside + y) * nside + x
    return y * nside + x


@njit(inline="always", **_JIT)
def prefetch_next_event(r, tpair, tcross, ppair, ccross, rec, img, cell, head, nside):
    """Large N, at the end of an event (when the records of the runner-up r, prefetched at its
    start, have arrived): what r's next event reads first.  A pair event: its partner's records,
    the int32 one (its collision counter, which decides whether the event still holds, and its
    image counters), x, v and clock, which the collision reads, and the event record, which the
    tree update reads.  A crossing: the list heads of the cell r enters (its move) and of the
    slab of cells beyond it (its scan) (measured: README, "Performance")."""
    if tpair[r] <= tcross[r]:
        p = ppair[r]
        if p >= 0:
            prefetch(tpair, p)
            prefetch(rec, p * R)
            prefetch(img, p * IR)
        return
    code = ccross[r]
    d = code >> 1
    s = 1 if code & 1 else -1
    x = cell[0, r] + (s if d == 0 else 0)
    y = cell[1, r] + (s if d == 1 else 0)
    z = (cell[2, r] + (s if d == 2 else 0)) if THREE_D else 0
    prefetch(head, wrapped_cell(x, y, z, nside))
    # the slab: one step further in d, every neighbour in the other dimensions
    x = x + (s if d == 0 else 0)
    y = y + (s if d == 1 else 0)
    z = z + (s if d == 2 else 0)
    for oa in range(-1, 2):
        for ob in range(-1 if THREE_D else 0, 2 if THREE_D else 1):
            if d == 0:
                k = wrapped_cell(x, y + oa, z + ob, nside)
            elif d == 1:
                k = wrapped_cell(x + oa, y, z + ob, nside)
            else:
                k = wrapped_cell(x + oa, y + ob, z, nside)
            prefetch(head, k)


@njit(**_JIT)
def run_events(t_limit, max_coll, now, rec, spin, partner, last, img, cell, head,
               nxt, prv, nside, w, L, coef, tc, ev, tpair, ppair, cpair, kpair, tcross, ccross,
               tt, tw, cnt, log_i, log_j, log_t, ncoll, t_last_coll):
    """Carry out events with time < t_limit until ncoll[0] reaches max_coll.
    now[0]: time of the last event; t_last_coll[0]: of the last collision."""
    N = partner.shape[0]
    while True:
        t = tt[TREE_ROOT]
        if t == INF:
            return NO_EVENTS
        if not (t < t_limit):
            return REACHED_TIME
        a = tw[TREE_ROOT]
        r = a
        if N >= PREFETCH_N:
            r = prefetch_runner_up(a, tt, tw, tpair, rec, img, N)
        if not (tpair[a] <= tcross[a]):
            # a cell crossing
            cnt[C_CROSS] += 1
            now[0] = t
            prefetch_path(a, tt, tw, N)
            sd, ss = move_cell(a, ccross[a], img, cell, head, nxt, prv, nside)
            predict(a, t, sd, ss, False, True, rec, partner, img, cell, head, nxt,
                    nside, w, L, N, ev, tpair, ppair, cpair, kpair, tcross, ccross)
            if N >= PREFETCH_N:
                prefetch_next_event(r, tpair, tcross, ppair, ccross, rec, img, cell, head, nside)
            tree_update(a, tt, tw, tpair, ppair, kpair, tcross)
            continue
        b = ppair[a]
        if kpair[a] == KIND_HORIZON or cpair[a] != ev[b]:
            # the horizon is reached (or the partner has collided since): predict a again
            if kpair[a] == KIND_HORIZON:
                cnt[C_HORIZON] += 1
                now[0] = t
            else:
                cnt[C_RESCAN] += 1
            prefetch_path(a, tt, tw, N)
            predict(a, now[0] if now[0] > t else t, -1, 0, True, False, rec, partner,
                    img, cell, head, nxt, nside, w, L, N, ev, tpair, ppair, cpair, kpair,
                    tcross, ccross)
            if N >= PREFETCH_N:
                prefetch_next_event(r, tpair, tcross, ppair, ccross, rec, img, cell, head, nside)
            tree_update(a, tt, tw, tpair, ppair, kpair, tcross)
            continue
        # a collision
        prefetch_path(a, tt, tw, N)
        prefetch_path(b, tt, tw, N)
        if t < t_last_coll[0]:
            t = t_last_coll[0]
            cnt[C_CLAMP] += 1
        collide_pair(a, b, t, rec, spin, partner, last, img, cell, w, L, coef, tc, cnt)
        ev[a] += 1
        ev[b] += 1
        now[0] = t
        t_last_coll[0] = t
        k = ncoll[0]
        if k < log_i.shape[0]:
            log_i[k] = a if a < b else b
            log_j[k] = b if a < b else a
            log_t[k] = t
        ncoll[0] = k + 1
        cnt[C_COLL] += 1
        predict(a, t, -1, 0, True, True, rec, partner, img, cell, head, nxt, nside, w,
                L, N, ev, tpair, ppair, cpair, kpair, tcross, ccross)
        predict(b, t, -1, 0, True, True, rec, partner, img, cell, head, nxt, nside, w,
                L, N, ev, tpair, ppair, cpair, kpair, tcross, ccross)
        if N >= PREFETCH_N:
            prefetch_next_event(r, tpair, tcross, ppair, ccross, rec, img, cell, head, nside)
        tree_update(a, tt, tw, tpair, ppair, kpair, tcross)
        tree_update(b, tt, tw, tpair, ppair, kpair, tcross)
        if ncoll[0] >= max_coll:
            return REACHED_COLLISIONS


@njit(**_JIT)
def predict_all(now, rec, partner, img, cell, head, nxt, nside, w, L, ev, tpair,
                ppair, cpair, kpair, tcross, ccross, tt, tw):
    N = partner.shape[0]
    for i in range(N):
        # i as the event loop's particle indices are (int32, read from the tree): one
        # compiled predict and scan for both callers, not one per integer type (their type
        # inference is most of a variant's compile time: 4 s per signature of scan in 2D)
        predict(np.int32(i), now, -1, 0, True, True, rec, partner, img, cell, head, nxt,
                nside, w, L, N, ev, tpair, ppair, cpair, kpair, tcross, ccross)
    tree_build(tt, tw, tpair, ppair, kpair, tcross)
