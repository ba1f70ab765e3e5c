"""Compiled event loops: one numba kernel per combination of compile-time effects.

One abstraction: :func:`build` returns the event-loop kernel for (dimension, rotation, t_c
model, all-pairs), compiled with ``numba.njit(cache=True)`` and no fastmath.  The physics is the
reference's: the collision rule and the contact times are the functions of
:mod:`reference.physics`, compiled here as they are, so both engines perform the same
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
* an array-backed tournament tree over the particles, ordered by (time, lower index, higher
  index), the reference's tie-break.  It replaced a binary heap of lazily invalidated entries
  (measured: README, "Performance").

The kernels allocate nothing, so they are compiled without numba's reference counting
(``_nrt=False``): with it, a third of the run time went to atomic increments and decrements of
the array arguments of every non-inlined call (measured with perf).

A smooth scene (rotation = False) compiles no spin code and allocates no spin array (the kernel
receives a size-0 placeholder it never reads); the t_c model likewise.
"""
from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path

import numba
from numba import njit

from reference import physics as P


def _source_fingerprint() -> str:
    """Hash of the sources compiled here.  numba's cache key covers a function's own bytecode
    and closure values but not the functions it calls in other files, so a change to
    reference/physics.py would otherwise load stale machine code (seen here)."""
    h = hashlib.sha256()
    for f in (Path(__file__), Path(__file__).with_name("_variant.py"), Path(P.__file__)):
        h.update(f.read_bytes())
    h.update(numba.__version__.encode())
    h.update(os.environ.get("ROUGHGAS_BOUNDSCHECK", "0").encode())
    return h.hexdigest()[:16]


SOURCE_FINGERPRINT = _source_fingerprint()
if not os.environ.get("NUMBA_CACHE_DIR"):
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    numba.config.CACHE_DIR = str(base / "roughgas" / f"numba-{SOURCE_FINGERPRINT}")

# never fastmath: NaN checks and bit-for-bit agreement depend on it.  No NRT: see above.
# error_model="numpy": a float division by zero gives inf or nan (IEEE) instead of numba's
# Python-style check and ZeroDivisionError before every division (+3 % in chunk medians at 3D
# N = 10976, rho = 0.25).  No kernel divides by zero on a valid state: the contact time's
# denominator is > 0, a crossing divides only by v != 0, the normal only by a contact distance
# near 1, everything else by L > 0; the value of every nonzero division is the same.
# ROUGHGAS_BOUNDSCHECK=1 compiles every kernel with index checks (slow; for debugging and for
# one test).
_JIT = dict(cache=True, _nrt=False, error_model="numpy", boundscheck=bool(int(os.environ.get("ROUGHGAS_BOUNDSCHECK", "0"))))

collide_2d = njit(**_JIT)(P.collide_2d)
collide_3d = njit(**_JIT)(P.collide_3d)
collide_smooth_2d = njit(**_JIT)(P.collide_smooth_2d)
collide_smooth_3d = njit(**_JIT)(P.collide_smooth_3d)
contact_time_2d = njit(**_JIT)(P.contact_time_2d)
contact_time_3d = njit(**_JIT)(P.contact_time_3d)
advance = njit(**_JIT)(P.advance)
image_shift = njit(**_JIT)(P.image_shift)
image_count = njit(**_JIT)(P.image_count)

INF = math.inf
KIND_COLLISION, KIND_CROSSING, KIND_HORIZON = 0, 1, 2
# status codes returned by the kernel
REACHED_TIME, REACHED_COLLISIONS, NO_EVENTS = 0, 1, 2
# counters
C_COLL, C_CROSS, C_HORIZON, C_RESCAN, C_CLAMP, C_TC = range(6)
N_COUNTERS = 6


@njit(**_JIT)
def quench_positions(x, v, clock, now, L):
    """Every particle advanced to now (the delayed update of App. B), folded into the box."""
    for i in range(x.shape[1]):
        for d in range(x.shape[0]):
            x[d, i] = advance(x[d, i], v[d, i], now - clock[i], L)


@njit(**_JIT)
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


@njit(**_JIT)
def sum_squares_soa(a):
    """sum of squares of a (D, N) array in the reference's (N, D) row order."""
    s = 0.0
    for i in range(a.shape[1]):
        for d in range(a.shape[0]):
            s += a[d, i] * a[d, i]
    return s


@njit(**_JIT)
def sum_fourth_soa(v):
    s = 0.0
    for i in range(v.shape[1]):
        w = 0.0
        for d in range(v.shape[0]):
            w += v[d, i] * v[d, i]
        s += w * w
    return s


# ------------------------------------------------------------------------ event tree --
# One entry per particle: its earliest pair event (tpair, partner ppair, the partner's collision
# counter cpair at prediction, kind kpair) and its next cell crossing (tcross, code ccross).  A
# tournament tree over the particles' earliest events finds the next event: leaves at N + i,
# node k the better of 2k and 2k + 1 (this layout works for any N), the root at 1; a node holds
# the time tt and the particle tw.  Order: time, then the key ((lo * (N + 1) + hi) << 2 | kind)
# of the event, which breaks ties of time as the reference does (lower, then higher particle
# index; a pair event before a crossing).  Keys are derived from the particle's arrays only when
# times tie.  An update walks one leaf-to-root path and stops where nothing changes.
# Measured against the binary heap of lazily invalidated entries it replaces: see README.


@njit(**_JIT)
def pack_key(lo, hi, kind, N):
    return ((lo * (N + 1) + hi) << 2) | kind


@njit(**_JIT)
def event_key(w, tpair, ppair, kpair, tcross, N):
    """The tie-break key of particle w's earliest event."""
    if tpair[w] <= tcross[w]:
        p = ppair[w]
        if w < p:
            return pack_key(w, p, kpair[w], N)
        return pack_key(p, w, kpair[w], N)
    return pack_key(N + w, 0, KIND_CROSSING, N)


@njit(**_JIT)
def _winner(c, tt, tw, tpair, ppair, kpair, tcross, N):
    """The child, c or c + 1, that holds the earlier event (time, then key).  Written as a
    selection: which child wins is a coin flip, and a branch on it mispredicts half the time."""
    tl = tt[c]
    tr = tt[c + 1]
    if tl == tr and tl != INF:  # rare: a tie of time
        kl = event_key(tw[c], tpair, ppair, kpair, tcross, N)
        kr = event_key(tw[c + 1], tpair, ppair, kpair, tcross, N)
        # equal keys: both particles of one pair hold its collision; the lower one carries it
        # out, as in the reference
        if kr < kl or (kr == kl and tw[c + 1] < tw[c]):
            return c + 1
        return c
    return c + (1 if tr < tl else 0)


@njit(**_JIT)
def tree_update(i, tt, tw, tpair, ppair, kpair, tcross):
    """Particle i's events changed: its leaf, then the path to the root."""
    N = tpair.shape[0]
    k = N + i
    tt[k] = tpair[i] if tpair[i] <= tcross[i] else tcross[i]
    k >>= 1
    while k >= 1:
        c = _winner(2 * k, tt, tw, tpair, ppair, kpair, tcross, N)
        t = tt[c]
        w = tw[c]
        if tw[k] == w and tt[k] == t and w != i:
            break  # this subtree's winner is unchanged, so is everything above it
        tt[k] = t
        tw[k] = w
        k >>= 1


@njit(**_JIT)
def tree_build(tt, tw, tpair, ppair, kpair, tcross):
    N = tpair.shape[0]
    for i in range(N):
        tw[N + i] = i
        tt[N + i] = tpair[i] if tpair[i] <= tcross[i] else tcross[i]
    for k in range(N - 1, 0, -1):
        c = _winner(2 * k, tt, tw, tpair, ppair, kpair, tcross, N)
        tt[k] = tt[c]
        tw[k] = tw[c]


# ----------------------------------------------------------------------------- kernels --
_CACHE: dict = {}


def build(D: int, rotation: bool, tc_model: bool, allpairs: bool):
    """The event loop for one combination of compile-time effects (cached per process; numba
    caches the machine code on disk across processes)."""
    key = (D, rotation, tc_model, allpairs)
    if key in _CACHE:
        return _CACHE[key]
    flags = {"THREE_D": D == 3, "ROT": rotation, "TC": tc_model, "ALL": allpairs}
    text = (Path(__file__).with_name("_variant.py")).read_text()
    for name, value in flags.items():
        text = text.replace(f"{name} = False  # @flag", f"{name} = {value}  # @flag", 1)
    tag = "".join("1" if v else "0" for v in flags.values())
    folder = Path(numba.config.CACHE_DIR or Path(__file__).parent / "__pycache__")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"roughgas_variant_{tag}.py"
    if not path.exists() or path.read_text() != text:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    import importlib.util
    import sys
    spec = importlib.util.spec_from_file_location(f"roughgas_variant_{tag}", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    kern = (mod.run_events, mod.predict_all)
    _CACHE[key] = kern
    return kern
