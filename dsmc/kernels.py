"""The compiled pieces of the DSMC engine: the random numbers, the flux-weighted contact normal,
the collision laws, and :func:`build`, which returns the compiled event loop of one variant.

Random numbers: SplitMix64 (Steele, Lea and Flood, OOPSLA 2014; passes BigCrush), a 64-bit
counter state kept in the engine's state array ``rng`` (so a checkpoint resumes bit for bit).
Uniform indices in [0, n) by Lemire's multiply-shift with rejection (exactly uniform, no modulo
bias); uniform reals from the top 53 bits.

The contact normal of an accepted pair (relative velocity g = v1 - v2, unit vector ghat) is drawn
directly from the flux-weighted law, density proportional to max(0, -g.n) on the unit circle or
sphere, so no second rejection is needed:

* 2D: with n = -(cos(theta) ghat + sin(theta) ghat_perp), theta in (-pi/2, pi/2) has density
  cos(theta)/2, whose distribution function is (1 + sin(theta))/2: sin(theta) = 2U - 1 and
  cos(theta) = sqrt(1 - sin^2) (no trigonometric function);
* 3D: n = -(ghat + m)/|ghat + m| with m uniform on the sphere (Marsaglia 1972).  The point
  p = ghat + m is uniform on the unit sphere about ghat, which passes through the origin; seen
  from the origin at angle theta from ghat it lies at distance 2 cos(theta), and the triangle
  (origin, centre, p) is isosceles, so the area element is dA = (2 cos theta)^2 dOmega / cos theta
  = 4 cos(theta) dOmega: the direction has density proportional to cos(theta) on the hemisphere
  about ghat, which is the flux weight.

In both, g.n < 0: the pair approaches in the physics convention (n from particle 2 to particle 1).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.collision import LAWS
from ..core.engine import C as _C, Status
from ..core.jit import JIT_OPTIONS as _JIT, jit, load_variant  # noqa: F401 (_JIT: for the variants)
from ..core.jit import prefetch  # noqa: F401 (the variants import it from here)
from ..core.jit import variant_source as _variant_source

__all__ = ["build", "COLLISION_FUNCTIONS", "next_u64", "uniform_mid", "uniform_index",
           "normal_2d", "normal_3d", "seed_state"]

INF = math.inf
REACHED_TIME, REACHED_COLLISIONS, NO_EVENTS = (int(Status.REACHED_TIME), int(Status.REACHED_COLLISIONS),
                                               int(Status.NO_EVENTS))

# The collision laws, compiled: the very functions of roughgas.core.physics that the other
# engines call, as the law names them (law.function(D, rotation)).
COLLISION_FUNCTIONS = {name: {(D, rot): jit(law.function(D, rot)) for D in (2, 3) for rot in (False, True)}
                       for name, law in LAWS.items()}

#: per law: the length of its coefficient row (3, or 5 with Coulomb friction: the variant passes
#: mu c_n and 1/(a q) after c_n, eta, c_w) and whether its rough function reports a counter
#: the index of the counter sliding_collisions (roughgas.core.engine.COUNTERS)
C_SLIDING = int(_C.SLIDING)
LAW_NCOEF = {name: law.ncoef for name, law in LAWS.items()}
LAW_COUNTS = {name: law.counter is not None for name, law in LAWS.items()}
for _name, _n in LAW_NCOEF.items():
    if _n not in (3, 5):
        raise RuntimeError(f"collision law {_name!r}: the DSMC loop passes 3 or 5 coefficients, "
                           f"not {_n}; extend dsmc/_variant.py run")

#: the loop takes the majorant anew every ``period`` collisions and recomputes everything (scale,
#: reference velocity, every speed bound) every FULL_EVERY-th time, and whenever the majorant
#: leaves its window.  The stored bounds follow every collision, so the periodic recomputation
#: only re-centres the reference velocity on the round-off drift of the centre of mass; 256
#: (every 32 collisions per particle) instead of 16: 1.04 of the rate at N = 10^5, 1.09 at 10^6
#: (paired, measured)
FULL_EVERY = 256

#: the loop prefetches the memory of the trials this many of them ahead, and of the candidates
#: (measured: 16 and 8 against 8 and 4, paired, the same collisions: 1.006 at N = 10^5, 1.076 at
#: 10^6, 1.072 at 10^7; 32 and 16: 1.073 at 10^6 before the draws' ring, 0.993 at 10^5 after);
#: the scratch array ``ring`` the engine passes holds their draws (RING_SLOTS of them)
TRIALS_AHEAD = np.uint64(16)
PAIRS_AHEAD = np.uint64(8)
RING_SLOTS = int(TRIALS_AHEAD + PAIRS_AHEAD)

#: the unit of the speed bounds (in the scaled unit of the velocities): every bound is a whole
#: number of quanta, so that their sum is an exact integer (the variants' speed_bound)
QUANTUM = 2.0 ** -28

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
M1 = np.uint64(0xBF58476D1CE4E5B9)
M2 = np.uint64(0x94D049BB133111EB)
S30, S27, S31, S32, S11 = (np.uint64(k) for k in (30, 27, 31, 32, 11))
LOW32 = np.uint64(0xFFFFFFFF)
TWO_M53 = 2.0 ** -53


@jit(inline="always")
def next_u64(rng):
    """SplitMix64: the next 64-bit output; the state rng[0] advances by the golden gamma."""
    s = rng[0] + GOLDEN
    rng[0] = s
    z = (s ^ (s >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return z ^ (z >> S31)


@jit(inline="always")
def splitmix(s):
    """SplitMix64 on a state held in a local variable: (new state, 64-bit output)."""
    s = s + GOLDEN
    z = (s ^ (s >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return s, z ^ (z >> S31)


@jit(inline="always")
def mix(s):
    """The SplitMix64 output function: the output of the generator whose state is s (so the
    k-th output of the stream with start state s0 is mix(s0 + k GOLDEN), a counter-based draw)."""
    z = (s ^ (s >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return z ^ (z >> S31)


@jit(inline="always")
def to_mid(z):
    """(k + 1/2) 2^-53 from the top 53 bits k of z: uniform in the open interval (0, 1)."""
    return (np.float64(z >> S11) + 0.5) * TWO_M53


@jit(inline="always")
def lemire_local(x, n, threshold, s):
    """:func:`lemire` on a local generator state s: (new state, index)."""
    m = x * n
    while (m & LOW32) < threshold:
        s, z = splitmix(s)
        m = (z >> S32) * n
    return s, np.int64(m >> S32)


@jit(inline="always")
def uniform_mid(rng):
    """A uniform real in the open interval (0, 1): (k + 1/2) 2^-53, k uniform in [0, 2^53)."""
    return (np.float64(next_u64(rng) >> S11) + 0.5) * TWO_M53


@jit(inline="always")
def lemire(x, n, threshold, rng):
    """Uniform in [0, n) from the 32-bit x (n < 2^32), Lemire's method: exact, rejecting the
    low part below threshold = 2^32 mod n (then drawing new 32-bit numbers)."""
    m = x * n
    while (m & LOW32) < threshold:
        m = (next_u64(rng) >> S32) * n
    return np.int64(m >> S32)


def lemire_threshold(n: int) -> int:
    """2^32 mod n: the rejection threshold of :func:`lemire`."""
    return (1 << 32) % n


@jit(inline="always")
def uniform_index(rng, n, threshold):
    """A uniform integer in [0, n)."""
    return lemire(next_u64(rng) >> S32, np.uint64(n), np.uint64(threshold), rng)


@jit(inline="always")
def normal_2d(rng, gx, gy, g):
    """The flux-weighted contact normal in 2D for g = (gx, gy), |g| = g > 0 (module docstring)."""
    inv = 1.0 / g
    hx = gx * inv
    hy = gy * inv
    s = 2.0 * uniform_mid(rng) - 1.0
    c = math.sqrt(1.0 - s * s)
    # ghat_perp = (-hy, hx)
    return -(c * hx - s * hy), -(c * hy + s * hx)


@jit(inline="always")
def normal_3d(rng, gx, gy, gz, g):
    """The flux-weighted contact normal in 3D for g = (gx, gy, gz), |g| = g > 0."""
    inv = 1.0 / g      # one division for ghat, one for the normal (not three each)
    hx = gx * inv
    hy = gy * inv
    hz = gz * inv
    while True:
        x1 = 2.0 * uniform_mid(rng) - 1.0
        x2 = 2.0 * uniform_mid(rng) - 1.0
        s = x1 * x1 + x2 * x2
        if s >= 1.0:
            continue
        f = 2.0 * math.sqrt(1.0 - s)
        px = hx + x1 * f
        py = hy + x2 * f
        pz = hz + (1.0 - 2.0 * s)
        p2 = px * px + py * py + pz * pz
        if p2 > 1e-200:     # m = -ghat has probability zero
            ip = -1.0 / math.sqrt(p2)
            return px * ip, py * ip, pz * ip


@jit
def sample_normals(rng, g, out):
    """Flux-weighted normals for the relative velocity g (D,), one per row of out: for tests."""
    D = g.shape[0]
    gg = 0.0
    for d in range(D):
        gg += g[d] * g[d]
    gn = math.sqrt(gg)
    for k in range(out.shape[0]):
        if D == 2:
            out[k, 0], out[k, 1] = normal_2d(rng, g[0], g[1], gn)
        else:
            out[k, 0], out[k, 1], out[k, 2] = normal_3d(rng, g[0], g[1], g[2], gn)


@jit
def sample_indices(rng, n, threshold, out):
    """Uniform indices in [0, n), for tests."""
    for k in range(out.shape[0]):
        out[k] = uniform_index(rng, n, threshold)


def _mix_py(s: int) -> int:
    M = (1 << 64) - 1
    z = ((s ^ (s >> 30)) * 0xBF58476D1CE4E5B9) & M
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
    return z ^ (z >> 31)


def seed_state(seed: int) -> np.ndarray:
    """The generators' state for a scene seed: [SplitMix64 state of the main stream (normals,
    second-stage uniforms, every redraw), trial counter (0), key of the trial stream,
    candidate counter (0), key of the candidate stream].  The main stream is seeded with a
    hash of the seed and a stream tag, so that it differs from the numpy PCG64 one of the
    initial state; the keys are hashes of that state with other tags.  Trial t uses output
    t + 1 of the SplitMix64 stream started at its key, mix(key + (t + 1) GOLDEN), and so does
    candidate c of the other (counter-based draws): they are known ahead of time (their
    memory can be prefetched) and depend on nothing else."""
    x = (int(seed) * 0x2545F4914F6CDD1D + 0xD5A61266F0C9392C) % (1 << 64)
    tkey = _mix_py((x ^ 0x6A09E667F3BCC908) % (1 << 64))
    pkey = _mix_py((x ^ 0xBB67AE8584CAA73B) % (1 << 64))
    return np.array([x, 0, tkey, 0, pkey], dtype=np.uint64)


# ------------------------------------------------------------------------ variants --
class Kernels(NamedTuple):
    """The compiled entry points of one variant."""
    run: object
    refresh: object
    schedule: object
    bounds_max: object


_CACHE: dict = {}
#: the template of the variants (read as text: a dependency for the fingerprint and the cache)
__templates__ = ("_variant",)
TEMPLATE = Path(__file__).with_name(__templates__[0] + ".py")


def variant_source(D: int, rotation: bool, law: str) -> str:
    """The template with its flags set (refuses if a flag line is not found exactly once)."""
    return _variant_source(TEMPLATE, {"THREE_D": D == 3, "ROT": rotation}, law, COLLISION_FUNCTIONS)


def build(D: int, rotation: bool, law: str = "constant_restitution") -> Kernels:
    """The DSMC loop of one (dimension, rotation, law), written from the template into the
    numba cache folder as a module of its own (:func:`roughgas.core.jit.load_variant`)."""
    key = (D, rotation, law)
    if key in _CACHE:
        return _CACHE[key]
    mod = load_variant(variant_source(*key), __name__.rpartition(".")[0] + "._variant",
                       f"dsmc_{D}{int(rotation)}_{law}")
    kern = Kernels(run=mod.run, refresh=mod.refresh_full, schedule=mod.schedule,
                   bounds_max=mod.bounds_max)
    _CACHE[key] = kern
    return kern
