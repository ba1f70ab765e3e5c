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
* lazy invalidation: every event carries the collision counters of its particles; each
  prediction pushes only the particle's earliest event; an event whose own particle is
  unchanged but whose partner has collided since triggers a re-prediction of that particle;
* an array-backed binary heap ordered by (time, lower index, higher index), the reference's
  tie-break.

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

# never fastmath: NaN checks and bit-for-bit agreement depend on it.  ROUGHGAS_BOUNDSCHECK=1
# compiles every kernel with index checks (slow; for debugging and for one test).
_JIT = dict(cache=True, _nrt=False, boundscheck=bool(int(os.environ.get("ROUGHGAS_BOUNDSCHECK", "0"))))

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
REACHED_TIME, REACHED_COLLISIONS, NO_EVENTS, HEAP_FULL = 0, 1, 2, 3
# counters
C_COLL, C_CROSS, C_HORIZON, C_STALE, C_RESCAN, C_CLAMP, C_TC, C_PUSH = range(8)
N_COUNTERS = 8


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


# ------------------------------------------------------------------------------- heap --
# An entry is four 8-byte words: the time; the ordering key ((lo * (N + 1) + hi) << 2 | kind),
# which breaks ties of time as the reference does (lower, then higher particle index); the
# particles (a << 32 | b, b a partner or a crossing code); their collision counters at
# prediction (ca << 32 | cb, 32 bits each).  Sifting moves a hole instead of swapping.
MASK32 = (1 << 32) - 1


@njit(**_JIT)
def heap_push(H, ht, hkey, hab, hc, t, key, ab, c):
    n = H[0]
    H[0] = n + 1
    while n > 0:
        p = (n - 1) >> 1
        if t < ht[p] or (t == ht[p] and key < hkey[p]):
            ht[n] = ht[p]
            hkey[n] = hkey[p]
            hab[n] = hab[p]
            hc[n] = hc[p]
            n = p
        else:
            break
    ht[n] = t
    hkey[n] = key
    hab[n] = ab
    hc[n] = c


@njit(**_JIT)
def _sift_down(n, p, ht, hkey, hab, hc, t, key, ab, c):
    while True:
        ch = 2 * p + 1
        if ch >= n:
            break
        if ch + 1 < n and (ht[ch + 1] < ht[ch] or (ht[ch + 1] == ht[ch] and hkey[ch + 1] < hkey[ch])):
            ch += 1
        if ht[ch] < t or (ht[ch] == t and hkey[ch] < key):
            ht[p] = ht[ch]
            hkey[p] = hkey[ch]
            hab[p] = hab[ch]
            hc[p] = hc[ch]
            p = ch
        else:
            break
    ht[p] = t
    hkey[p] = key
    hab[p] = ab
    hc[p] = c


@njit(**_JIT)
def heap_pop(H, ht, hkey, hab, hc):
    """Remove the top entry (the caller has read it)."""
    n = H[0] - 1
    H[0] = n
    if n > 0:
        _sift_down(n, 0, ht, hkey, hab, hc, ht[n], hkey[n], hab[n], hc[n])


@njit(**_JIT)
def pack_key(lo, hi, kind, N):
    return ((lo * (N + 1) + hi) << 2) | kind


@njit(**_JIT)
def heap_compact(H, ht, hkey, hab, hc, ev):
    """Drop the entries whose own particle has collided since (they can never act; an entry
    whose partner changed must stay: it triggers a re-prediction), then restore the heap."""
    n = 0
    for p in range(H[0]):
        if (hc[p] >> 32) == (ev[hab[p] >> 32] & MASK32):
            ht[n] = ht[p]
            hkey[n] = hkey[p]
            hab[n] = hab[p]
            hc[n] = hc[p]
            n += 1
    H[0] = n
    for start in range((n - 2) // 2, -1, -1):
        _sift_down(n, start, ht, hkey, hab, hc, ht[start], hkey[start], hab[start], hc[start])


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
