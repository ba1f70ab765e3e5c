"""Compiled event loops: one numba kernel per combination of compile-time effects.

One abstraction: :func:`build` returns the compiled :class:`Kernels` (event loop and
prediction) for (dimension, rotation, t_c model, all-pairs, collision law), from the template
:mod:`._variant`.  The physics is the
reference's: the collision rule and the contact times are the functions of
:mod:`roughgas.core.physics`, compiled here as they are, so both engines perform the same
floating-point operations in the same order.  What is new here is only the scheduling:

* linked cells of side >= 1 diameter with cell-crossing events (``allpairs`` = False), or, for
  boxes shorter than three cells, all pairs at the minimum image with a re-prediction horizon
  (L/2 - 1)/|v_ij| as in the reference;
* per-particle clocks (the delayed update of App. B) and integer image counters, so a
  particle's current wrapped position is x + v (t - clock) - img L without touching x;
* one earliest pair event and one next crossing per particle; lazy invalidation by collision
  counters: a pair event carries its partner's counter at prediction, and one whose partner has
  collided since triggers a re-prediction of the particle when it comes up (nothing is ever
  searched for and deleted);
* an array-backed 4-ary tournament tree over the particles, ordered by (time, lower index,
  higher index), the reference's tie-break.  It replaced a binary tournament tree, which had
  replaced a binary heap of lazily invalidated entries (measured: README, "Performance").

Compilation options and the disk cache: :mod:`roughgas.core.jit` (no fastmath, no NRT).

A smooth scene (rotation = False) compiles no spin code and allocates no spin array (the kernel
receives a size-0 placeholder it never reads); the t_c model likewise.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

from ..core import physics as P
from ..core.collision import LAWS
from ..core.engine import Status
from ..core.jit import JIT_OPTIONS as _JIT, jit, load_variant  # noqa: F401 (_JIT: for the variants)
from ..core.jit import variant_source as _variant_source

# The collision laws, compiled: the very functions of roughgas.core.physics that the reference
# engine calls as Python (name -> (rough 2D, rough 3D, smooth 2D, smooth 3D)).
COLLISION_FUNCTIONS = {name: tuple(jit(getattr(P, f)) for f in (law.rough_2d, law.rough_3d,
                                                                 law.smooth_2d, law.smooth_3d))
                       for name, law in LAWS.items()}
#: per law: whether its rough functions take the two Coulomb-friction coefficients after
#: (c_n, eta, c_w) (the variants pass a coefficient row of 3 or 5 entries), and whether they
#: report the counter of the law (their last returned value)
LAW_NCOEF = {name: law.ncoef for name, law in LAWS.items()}
LAW_COUNTS = {name: law.counter is not None for name, law in LAWS.items()}
for _name, _n in LAW_NCOEF.items():
    if _n not in (3, 5):
        raise RuntimeError(f"collision law {_name!r}: the event loop passes 3 or 5 coefficients, "
                           f"not {_n}; extend fast/_variant.py collide_pair")
contact_time_2d = jit(P.contact_time_2d)
contact_time_3d = jit(P.contact_time_3d)
advance = jit(P.advance)
image_shift = jit(P.image_shift)
image_count = jit(P.image_count)

INF = math.inf
# The particle record: x, v and the particle's clock of one particle side by side in one row of
# R float64 (64 bytes, one cache line: the record array is 64-byte aligned), so that a candidate
# of a neighbour scan loads one line for them instead of seven (measured: README, "Performance").
# Columns: x at XO + d, v at VO + d, the clock at CO (the same in 2D).  The int32 record of a
# particle, IR entries: image counters at IO + d, cell coordinates at CELLO + d, the last
# partner at PO, the particle's collision counter at EVO: a scan loads this record of every
# candidate for its image counters, so the counter of the partner it finds (which the pair event
# keeps) is in the cache, not one more load from memory at large N (measured: README,
# "Performance").  The next particle of the particle's cell (the linked cells) is column NX of
# the record, as a float64 (exact for N < 2^53): the scan follows it from record to record;
# the previous one is in the event record (fast.engine.EVENT_DTYPE).
R, XO, VO, CO, NX = 8, 0, 3, 6, 7
IR, IO, CELLO, PO, EVO = 8, 0, 3, 6, 7
KIND_COLLISION, KIND_CROSSING, KIND_HORIZON = 0, 1, 2
# status codes returned by the kernel: those of the engine interface
REACHED_TIME, REACHED_COLLISIONS, NO_EVENTS = (int(Status.REACHED_TIME), int(Status.REACHED_COLLISIONS),
                                               int(Status.NO_EVENTS))
# counters: indices of roughgas.core.engine.COUNTERS
C_COLL, C_CROSS, C_HORIZON, C_RESCAN, C_CLAMP, C_TC, C_EQUILIBRATION, C_SLIDING = range(8)
N_COUNTERS = 8


@jit
def quench_positions(x, v, clock, now, L):
    """Every particle advanced to now (the delayed update of App. B), folded into the box."""
    for i in range(x.shape[1]):
        for d in range(x.shape[0]):
            x[d, i] = advance(x[d, i], v[d, i], now - clock[i], L)


@jit
def build_cells(x, w, nside, cell, head, nxt, prv, img):
    """Cell coordinates from positions in [0, L), linked lists, image counters 0."""
    D = x.shape[0]
    head[:] = -1
    img[:, :] = 0
    cell[:, :] = 0
    for i in range(x.shape[1]):
        c = 0
        for d in range(D - 1, -1, -1):
            k = int(math.floor(x[d, i] / w))
            if k >= nside:
                k = nside - 1
            elif k < 0:
                k = 0
            cell[d, i] = k
            c = c * nside + k
        prv[i] = -1
        nxt[i] = head[c]
        if head[c] >= 0:
            prv[head[c]] = i
        head[c] = i


@jit
def sum_squares_soa(a):
    """sum of squares of a (D, N) array in the reference's (N, D) row order."""
    s = 0.0
    for i in range(a.shape[1]):
        for d in range(a.shape[0]):
            s += a[d, i] * a[d, i]
    return s


# ------------------------------------------------------------------------ event tree --
# One entry per particle: its earliest pair event (tpair, partner ppair, the partner's collision
# counter cpair at prediction, kind kpair) and its next cell crossing (tcross, code ccross).  A
# 4-ary tournament tree over the particles' earliest events finds the next event; a node holds
# the time tt and the particle tw of the best of its ARITY children.  Order: time, then the key
# ((lo * (N + 1) + hi) << 2 | kind) of the event, which breaks ties of time as the reference
# does (lower, then higher particle index; a pair event before a crossing), then the particle.
# Keys are derived from the particle's arrays only when times tie.
#
# Layout: a complete ARITY-ary heap of M leaves, M = N padded with at most ARITY - 2 leaves of
# time +inf so that every internal node has ARITY children ((M - 1) divisible by ARITY - 1),
# I = (M - 1) / (ARITY - 1) internal nodes.  Heap node k (root 0, children ARITY k + 1 ..
# ARITY k + ARITY) lies at array position k + ARITY - 1, so that the root is at TREE_ROOT =
# ARITY - 1, the children of position p are the ARITY positions from ARITY (p - ARITY + 2), a
# group aligned on a multiple of ARITY (the 4 times of a group are 32 bytes of one cache line),
# the parent of position q is (q >> LOG_ARITY) + ARITY - 2, its siblings q ^ 1 .. q ^ (ARITY - 1),
# and particle i's leaf is at position tree_leaf_base(N) + i.  For ARITY = 2 this would be the
# binary layout (root 1, leaves N + i) that it replaced.  The update below made the gain (1.07
# to 1.18 times the collision rate), in the binary layout as much as in this one (measured:
# README, "Performance"); 4-ary is kept for its 16 bytes per particle instead of 24.
# An update walks one leaf-to-root path and stops where nothing changes.
ARITY = 4
LOG_ARITY = ARITY.bit_length() - 1
TREE_ROOT = ARITY - 1


@jit
def tree_sizes(N):
    """(M leaves, I internal nodes, S array size) of the tree over N >= 1 particles; tt and tw
    have S entries (about 4/3 N + 4: 16 bytes per particle)."""
    M = N + ((ARITY - 1) - (N - 1) % (ARITY - 1)) % (ARITY - 1)
    I = (M - 1) // (ARITY - 1)
    return M, I, ARITY * (I + 1)


@jit
def tree_leaf_base(N):
    """The position of particle 0's leaf (S - M)."""
    M, _, S = tree_sizes(N)
    return S - M


@jit
def pack_key(lo, hi, kind, N):
    return ((lo * (N + 1) + hi) << 2) | kind


@jit
def event_key(w, tpair, ppair, kpair, tcross, N):
    """The tie-break key of particle w's earliest event."""
    if tpair[w] <= tcross[w]:
        p = ppair[w]
        if w < p:
            return pack_key(w, p, kpair[w], N)
        return pack_key(p, w, kpair[w], N)
    return pack_key(N + w, 0, KIND_CROSSING, N)


@jit(inline="always")
def _comes_before(tb, wb, ta, wa, tpair, ppair, kpair, tcross, N):
    """Whether the event (tb, particle wb) comes before (ta, wa): time, then key, then particle
    (equal keys: both particles of one pair hold its collision; the lower one carries it out,
    as in the reference)."""
    if ta == tb and ta != INF:  # rare: a tie of time
        ka = event_key(wa, tpair, ppair, kpair, tcross, N)
        kb = event_key(wb, tpair, ppair, kpair, tcross, N)
        return kb < ka or (kb == ka and wb < wa)
    return tb < ta


@jit
def _level_in_full(q, tt, tw, tpair, ppair, kpair, tcross, N):
    """The best of position q and its siblings in the full order: one level of an update where
    times tie, and of a build (q the group's first position)."""
    t = tt[q]
    w = tw[q]
    for j in range(1, ARITY):
        if _comes_before(tt[q ^ j], tw[q ^ j], t, w, tpair, ppair, kpair, tcross, N):
            t = tt[q ^ j]
            w = tw[q ^ j]
    return t, w


@jit
def tree_update(i, tt, tw, tpair, ppair, kpair, tcross):
    """Particle i's events changed: its leaf, then the path to the root."""
    N = tpair.shape[0]
    q = tree_leaf_base(N) + i
    t = tpair[i] if tpair[i] <= tcross[i] else tcross[i]
    tt[q] = t
    while q > TREE_ROOT:
        # the best of the siblings by time alone, as selections (which one wins is a coin flip,
        # a branch on it mispredicts), independent of the carried (t, w), so that these loads
        # and compares overlap the level below; and whether any comparison was a tie of finite
        # times.  The winner is carried as a position (q itself, whose tw holds w, or a
        # sibling) and its particle loaded once.
        c = q ^ 1
        ts = tt[c]
        tie = False
        for j in range(2, ARITY):
            tj = tt[q ^ j]
            tie = tie | ((tj == ts) & (tj != INF))
            b = tj < ts
            ts = tj if b else ts
            c = (q ^ j) if b else c
        tie = tie | ((t == ts) & (t != INF))
        b = ts < t
        t = ts if b else t
        c = c if b else q
        if tie:  # rare: the full order (key, then particle) decides
            t, w = _level_in_full(q, tt, tw, tpair, ppair, kpair, tcross, N)
        else:
            w = tw[c]
        p = (q >> LOG_ARITY) + (ARITY - 2)
        if tw[p] == w and tt[p] == t and w != i:
            break  # this subtree's winner is unchanged, so is everything above it
        tt[p] = t
        tw[p] = w
        q = p


@jit
def tree_build(tt, tw, tpair, ppair, kpair, tcross):
    N = tpair.shape[0]
    base = tree_leaf_base(N)
    tt[:] = INF
    tw[:] = 0
    for i in range(N):
        tw[base + i] = i
        tt[base + i] = tpair[i] if tpair[i] <= tcross[i] else tcross[i]
    for p in range(base - 1, TREE_ROOT - 1, -1):
        tt[p], tw[p] = _level_in_full(ARITY * (p - ARITY + 2), tt, tw, tpair, ppair, kpair,
                                      tcross, N)


# ----------------------------------------------------------------------------- kernels --
class Kernels(NamedTuple):
    """The compiled entry points of one variant."""
    run_events: object
    predict_all: object


_CACHE: dict = {}
#: the template module of the variants (read as text; roughgas.core.sources counts it as a
#: dependency of this module, for the code fingerprint and the numba cache)
__templates__ = ("_variant",)
TEMPLATE = Path(__file__).with_name(__templates__[0] + ".py")


def variant_source(D: int, rotation: bool, tc_model: bool, allpairs: bool, law: str) -> str:
    """The template with its flags set (refuses if a flag line is not found exactly once)."""
    return _variant_source(TEMPLATE, {"THREE_D": D == 3, "ROT": rotation, "TC": tc_model,
                                      "ALL": allpairs}, law, COLLISION_FUNCTIONS)


def build(D: int, rotation: bool, tc_model: bool, allpairs: bool,
          law: str = "constant_restitution") -> Kernels:
    """The event loop for one combination of compile-time effects (cached per process; numba
    caches the machine code on disk across processes)."""
    key = (D, rotation, tc_model, allpairs, law)
    if key in _CACHE:
        return _CACHE[key]
    # the dimension by value (a truthiness flag gave 2D and 3D one file, rewritten in turn, so
    # that each process that used both recompiled both: numba keys its cache by the file's stamp)
    tag = f"{D}d_" + "".join("1" if v else "0" for v in key[1:4]) + f"_{law}"
    mod = load_variant(variant_source(*key), __name__.rpartition(".")[0] + "._variant", tag)
    kern = Kernels(run_events=mod.run_events, predict_all=mod.predict_all)
    _CACHE[key] = kern
    return kern
