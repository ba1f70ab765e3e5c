"""The DSMC engine: direct simulation Monte Carlo of the homogeneous Enskog-Boltzmann equation.

One abstraction: :class:`DSMCEngine` implements the engine interface of
:mod:`roughgas.core.engine` over a :class:`DSMCState` of velocities and spins only (no
positions), advanced by the compiled loop of :mod:`._variant`.  Molecular chaos holds exactly
(any pair may collide, independently of where it is); the velocity distribution is whatever the
collisions make it.  This is the rung between the Gaussian theory and the event-driven engines:
it keeps molecular chaos and drops only the Gaussian assumption (issue 14).

The process (an exact Markov jump process, no time step).  Every unordered pair {i, j}
collides at rate k E_n[max(0, -g.n)] = k c_D |g|, g = v_i - v_j, with the normal n uniform on
the unit circle/sphere in that average; c_D = E_n[max(0, -ghat.n)] = 1/pi in 2D and 1/4 in 3D.
Given that the pair collides, n has density proportional to max(0, -g.n) (the flux weight; drawn
directly, :mod:`.kernels`), so (v_i - v_j).n < 0: the pair approaches in the physics
convention (n from particle 2 to particle 1), which matters since the rough rule is not
symmetric under n -> -n.  Simulated by thinning with a bound per pair.  Each particle stores
S_i, a float32 upper bound of |v_i - V|: |v_i - V| (1 + 2^-20) rounded to float32 (the factor
exceeds every round-off) and then up to a whole number of quanta of 2^-28 (of the scale at
which max |v| is about 1), so that S_i + S_j >= |v_i - V| + |v_j - V| >= |g| for any fixed V
(the mean velocity at the last recomputation: it keeps the bounds tight when the round-off
drift of the centre of mass is no longer small against the thermal speeds), and the sum
sum_i S_i is an exact integer number of quanta, kept exactly from collision to collision.
Candidate pairs come at the total rate Lambda = k c_D (N - 1) sum_i S_i, each pair {i, j}
with probability (S_i + S_j) / ((N - 1) sum_i S_i), and are accepted with probability
|g| / (S_i + S_j): each pair collides at the rate k c_D |g|, exactly.  A candidate is drawn
as i with probability S_i / sum_i S_i (trials: i uniform, kept with probability S_i / SMAX,
SMAX >= every S_i) and j uniform among the other N - 1, which gives the pair that
probability; the accepted pair is put in a random order, so that every ordered pair (i, j)
is the next with probability |g_ij| / sum |g| (tested).  Only the trials depend on how far
the largest bound is above the others (about 3 trials per candidate, each reading one S);
about 1.5 candidates per collision read the velocities.  After each collision S_i, S_j,
their sum and SMAX follow the new speeds at once (a collision can increase one speed);
every ``period`` collisions SMAX = max_i S_i is taken anew from the stored bounds (it only
grows in between, which costs trials, not exactness), and every 256th time (or when SMAX
leaves [1/4, 4)) everything (scale, reference velocity, every bound and their sum) is
recomputed exactly.  The trials and the candidates are drawn from two counter-based streams
(trial t from output t + 1 of a SplitMix64 stream with its own key: i from its high, the
uniform from its low 32 bits; candidate c likewise: j, and the uniform of its waiting time),
independent of the state, so the loop prefetches the memory of trials and candidates some
steps ahead (a cache hint: it changes no number).
Rejections change nothing, so the state holds only the next *accepted* candidate (pair and
time, the waiting time being the sum of one Exp(1)/Lambda per candidate, trials take no
time); a call of
``advance(t_limit, ...)`` carries out the pending collisions with time < t_limit, so chunk
and checkpoint boundaries change nothing (tested).

The collision frequency.  For a Maxwellian of temperature T, g has variance 2T per component
and E[c_D |g|] = sqrt(T/pi) in both dimensions (2D: E|g| = sqrt(pi T), c_D = 1/pi; 3D:
E|g| = 4 sqrt(T/pi), c_D = 1/4).  Each particle has N - 1 partners, so the mean collision rate
per particle is (N - 1) k sqrt(T/pi); choosing

    k = G sqrt(pi) / (2 (N - 1)),   G = :func:`time_scale` (Eqs. 14/20 with g(2a), Eqs. 23/24),

makes it nu_E = G T^(1/2) / 2, the Enskog frequency of the event-driven runs (for n = N/V this
is k = S_D sigma^(D-1) g(2a) / V * N/(N - 1), S_D = 2 pi, 4 pi: the Enskog-Boltzmann collision
kernel with the density of the N - 1 partners taken as N/V).  So t, tau and collisions per
particle mean what they mean in the event-driven runs.  With lam0 = N G sqrt(pi) c_D / 4,
k c_D = 2 lam0 / (N (N - 1)) and Lambda = (2 lam0 / N) sum_i S_i (physical).

Exact rescaling.  Velocities and spins are stored as physical / 2^EXP (EXP an integer in the
state); when the bound of max |v|^2 leaves [1/4, 4) at a recomputation, both are multiplied by
a power of two (exact in binary floating point, as is the collision rule under it: it is linear
in (v, omega)).  Rates and times use the physical sum of the bounds (its quanta times
2^(EXP - 28), exact), so the process does not depend on the rescaling (only the bounds of
particles slower than a quantum of the scale do, which costs trials, not exactness), and
cooling over hundreds of decades loses nothing.  T, R and snapshots are physical.  The centre-of-mass velocity is zero up to round-off;
when that round-off drift exceeds 2^-26 of the largest thermal speed (the gas has cooled by
some 30 decades), a Galilean boost at a recomputation removes it (ints[BOOSTS] counts them),
so that the relative velocities keep their digits.

Random numbers: SplitMix64 (:mod:`.kernels`), a main stream and the trials' and the
candidates' counters and keys in the state, seeded from the scene's seed: the same scene and seed give a bit-identical energies.csv.

The run: the initial velocities of :func:`roughgas.core.initial.initial_positions_velocities`
(its positions are not used), ``scene.equilibration`` collisions per particle with the elastic
smooth law (row 1 of the coefficients), then the quench as in the event-driven engines: T = 1
exactly (v *= 1/sqrt(T)), R = 0, t = 0, counters reset, ``counters["equilibration_collisions"]``
the number of equilibration collisions.

What has no meaning here: positions.  ``snapshot().positions`` are placeholders, the sites of
the lattice of the scene in order (distinct and inside the box, so that the runner's state
check on resume passes); they do not move and mean nothing.  The t_c model (it needs the time
since a particle's last collision with its neighbours in space; refused with a SceneError) and
inelastic collapse (a clustering in space; with molecular chaos it cannot occur) do not exist.

Memory: state bytes per particle = the packed record of velocities, spins and collision
count (32 in 2D and in 3D smooth, 64 in 3D rough) + 4 (speed bounds): 68 in 3D rough, 36
otherwise; the placeholder positions, made once on the first snapshot, add 8 D.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from ..core.engine import COUNTERS, C, Engine, aligned
from ..core.initial import initial_positions_velocities
from ..core.observables import sum_squares, times_power_of_two
from ..core.scene import SceneError, lattice_sites_per_side
from ..core.units import RADIUS, number_density
from . import kernels as K

__all__ = ["DSMCEngine", "DSMCState", "time_scale", "contact_g", "collision_rate_constant",
           "mean_flux_factor"]

NCOLL, NTOTAL, EXP, PI, PJ, BOOSTS, SSUM = 0, 1, 2, 3, 4, 5, 6
TIME, PEND_T, SMAX, VREF = 0, 1, 2, 3


def contact_g(dim: int, volume_fraction: float) -> float:
    """g(2a): Eq. (23) in 2D (Henderson), Eq. (24) in 3D (Carnahan-Starling); a copy of
    :func:`roughgas.theory.constants.contact_g` (the engine may not import the theory; the
    tests check that they agree)."""
    rho = float(volume_fraction)
    if dim == 2:
        return (1.0 - 7.0 * rho / 16.0) / (1.0 - rho) ** 2
    return (1.0 - rho / 2.0) / (1.0 - rho) ** 3


def time_scale(dim: int, volume_fraction: float) -> float:
    """G of Eq. (14), 8 a (N/V) sqrt(pi/m) g(2a), in 2D and of Eq. (20),
    8 (2a)^2 (N/V) sqrt(pi/m) g(2a), in 3D (m = 1): nu_E = G T^(1/2)/2.  A copy of
    :func:`roughgas.theory.time_scale` (tested to agree)."""
    n = number_density(dim, volume_fraction)
    g = contact_g(dim, volume_fraction)
    a = RADIUS
    return 8.0 * a * n * math.sqrt(math.pi) * g if dim == 2 else 8.0 * (2 * a) ** 2 * n * math.sqrt(math.pi) * g


def mean_flux_factor(dim: int) -> float:
    """c_D = E[max(0, -ghat.n)] over n uniform on the unit circle (1/pi) or sphere (1/4)."""
    return 1.0 / math.pi if dim == 2 else 0.25


def collision_rate_constant(dim: int, volume_fraction: float, particles: int) -> float:
    """k of the pair rate k E_n[max(0, -g.n)]: G sqrt(pi) / (2 (N - 1)) (module docstring)."""
    return time_scale(dim, volume_fraction) * math.sqrt(math.pi) / (2.0 * (particles - 1))


@dataclass
class DSMCState:
    """Every array of a DSMC run (what a checkpoint holds); indices into ints and reals: see
    :mod:`._variant`."""
    v: np.ndarray         # (N, D) velocities / 2^EXP
    w: np.ndarray         # (N, 1 or 3) spins / 2^EXP with rotation, else (0, 1 or 3)
    sp: np.ndarray        # (N,) float32 bounds S_i >= |v_i - V| / 2^EXP, whole quanta
    count: np.ndarray     # (N,) collisions of each particle since the start
    rng: np.ndarray       # (5,) uint64: SplitMix64 state, trial counter and key, candidate
                          # counter and key
    ints: np.ndarray      # (7,) collisions since the quench, since the start, EXP, pending i, j,
                          # drift removals, sum of the speed bounds in quanta
    reals: np.ndarray     # (6,) time of the last collision, of the pending one, SMAX >= max_i S_i,
                          # V (3, zero-padded in 2D) the reference of the bounds
    counters: np.ndarray  # (len(COUNTERS),) int64


class DSMCEngine(Engine):
    """DSMC of the homogeneous Enskog-Boltzmann equation; see the module docstring."""

    name = "dsmc"
    #: no positions: observables that need them (flow_energy, density_contrast) are refused
    has_positions = False
    #: measured as for the event-driven engines (Engine.TRANSIENT_BYTES_PER_PARTICLE), runs of
    #: N = 10^6 and 2 10^6: 80 in 2D, 136 in 3D (the velocities and spins of a sample and of the start)
    TRANSIENT_BYTES_PER_PARTICLE = {2: 80, 3: 136}

    def __init__(self, scene, log_capacity: int = 0):
        if scene.contact_time > 0.0:
            raise SceneError(f"contact_time = {scene.contact_time:g}: the t_c model needs the "
                             f"particles' positions in space, which the dsmc engine does not have "
                             f"(use contact_time = 0, or the fast or reference engine)")
        if scene.particles < 2:
            raise SceneError("particles: the dsmc engine needs at least 2")
        if scene.particles >= 2 ** 31:
            raise SceneError(f"particles = {scene.particles}: the dsmc engine takes fewer than 2^31")
        super().__init__(scene, log_capacity)
        D, N = self.D, self.N
        self.rotating = self.effects.rotation
        self.kern = K.build(D, self.rotating, self.law.name)
        self.coef = np.array(self.coefficients, dtype=float)
        self.G = time_scale(D, scene.volume_fraction)
        self.lam0 = N * self.G * math.sqrt(math.pi) * mean_flux_factor(D) / 4.0
        #: the majorant max_i S_i is recomputed every this many collisions since the start (a
        #: quarter of a collision per particle: one pass over the float32 bounds), everything
        #: (scale, drift, every bound) every K.FULL_EVERY = 256 times that (32 per particle)
        self.period = max(1, N // 8)
        self.thr_n = K.lemire_threshold(N)
        #: scratch for the loop: the draws of the next trials and candidates, filled from the
        #: state's counters at the start of each call (so not part of the state)
        self._ring = np.zeros(K.RING_SLOTS, np.uint64)
        self._positions = None

    def variant(self) -> dict:
        return {**super().variant(), "majorant_refresh_period": self.period,
                "full_recompute_period": self.period * K.FULL_EVERY,
                "random_numbers": "splitmix64"}

    # ---- state -------------------------------------------------------------------------------
    def _allocate(self) -> DSMCState:
        v, w, count = self._packed_record()
        return DSMCState(v=v, w=w, sp=np.zeros(self.N, np.float32), count=count,
                         rng=K.seed_state(self.scene.seed),
                         ints=np.array([0, 0, 0, -1, -1, 0, 0], np.int64),
                         reals=np.array([0.0, math.inf, 0.0, 0.0, 0.0, 0.0]),
                         counters=np.zeros(len(COUNTERS), np.int64))

    def _packed_record(self):
        """v (N, D), w (N, 2D - 3; (0, 2D - 3) without rotation) and count (N,) as views into one
        record per particle, [v, w, count] side by side: 32 bytes (2D, and 3D smooth) or 64
        (3D rough), aligned to 64 bytes.  An accepted candidate's velocities, spins and
        collision count are then one cache line, which the loop prefetches ahead with the
        velocities (measured at N = 10^6, 3D rough, against three arrays: about 1.6 times the
        collisions per second, with the cheaper refresh of the majorant; README).  The layout
        changes no number; a checkpoint holds v, w and count as arrays of their own, as
        before, and a restore packs them back."""
        D, N = self.D, self.N
        ns = 1 if D == 2 else 3
        nw = ns if self.effects.rotation else 0
        width = 8 if D + nw + 1 > 4 else 4
        self._record = aligned(N * width, np.float64, 0.0).reshape(N, width)
        v = self._record[:, :D]
        w = self._record[:, D:D + nw] if nw else np.zeros((0, ns))
        count = self._record.view(np.int64)[:, D + nw]
        return v, w, count

    def _restored(self):
        """A restored state has v, w and count as arrays of their own: back into the record."""
        s = self.state
        v, w, count = self._packed_record()
        v[:] = s.v
        if self.rotating:
            w[:] = s.w
        count[:] = s.count
        s.v, s.w, s.count = v, w, count

    def state_nbytes(self) -> int:
        """Bytes of every array of the state, the padding of the packed record included."""
        s = self.state
        inside = s.v.nbytes + s.count.nbytes + (s.w.nbytes if self.rotating else 0)
        return super().state_nbytes() - inside + self._record.nbytes

    def _run(self, t_limit, max_coll, coef) -> int:
        s = self.state
        return self.kern.run(float(t_limit), int(max_coll), s.v, s.w, s.sp, s.count, s.rng, s.ints,
                             s.reals, s.counters, coef, self.lam0, self.period, self.thr_n,
                             self._ring)

    def _begin(self):
        """Exact majorant and scale, then the first pending collision after reals[TIME]."""
        s = self.state
        self.kern.refresh(s.v, s.w, s.sp, s.ints, s.reals)
        self._schedule()

    def _schedule(self):
        """The pending collision: the next accepted candidate after reals[TIME] (draws random
        numbers; changes no velocity)."""
        s = self.state
        self.kern.schedule(s.v, s.w, s.sp, s.count, s.rng, s.ints, s.reals, self.lam0, self.thr_n,
                           self._ring)

    def candidate_rate(self) -> float:
        """Lambda, the candidates' total rate now (physical): k (N - 1) sum_i S_i with
        k = 2 lam0 / (N (N - 1)), the sum being ints[SSUM] quanta (module docstring)."""
        s = self.state
        return math.ldexp((2.0 * self.lam0 / self.N) * K.QUANTUM * float(s.ints[SSUM]), int(s.ints[EXP]))

    def no_events_reason(self) -> str:
        """DSMC has no receding pairs: NO_EVENTS means that the candidates' rate Lambda
        (:meth:`candidate_rate`, physical) or the next collision's time left the float64 range, which a gas
        reaches only by cooling for hundreds of decades of T (t grows like T^(-1/2))."""
        s = self.state
        lam = self.candidate_rate()
        what = (f"the candidates' rate Lambda = {lam!r} is no longer a positive finite number"
                if not (0.0 < lam < math.inf) else
                f"the time of the next collision overflowed float64 (last collision at t = {self.time!r})")
        return (f"DSMC: no further collision can be timed: {what}; the gas has cooled beyond the "
                f"range of float64 (speeds of order 2^{int(s.ints[EXP])}). Stop the run earlier "
                f"(stop.temperature, stop.time or stop.collisions_per_particle).")

    # ---- the engine interface -----------------------------------------------------------------
    def _advance(self, t_limit: float, max_collisions: int) -> int:
        return self._run(t_limit, max_collisions, self.coef[0])

    def _start(self):
        sc, s = self.scene, self.state
        _, vel = initial_positions_velocities(sc)
        s.v[:] = vel
        s.w[:] = 0.0
        s.ints[:] = [0, 0, 0, -1, -1, 0, 0]
        s.reals[:] = [0.0, math.inf, 0.0, 0.0, 0.0, 0.0]
        c0 = _time.perf_counter()
        self._begin()
        self._run(-math.inf, 0, self.coef[1])  # compiles (or loads) the loop
        self.compile_seconds = _time.perf_counter() - c0
        target = int(round(sc.equilibration * self.N / 2))
        # elastic smooth (row 1): with rotation the rough function with eta = c_w = 0, which
        # gives bitwise the smooth velocities and leaves the spins at 0 (as the fast engine)
        if target > 0 and self._run(math.inf, target, self.coef[1]) != K.REACHED_COLLISIONS:
            raise RuntimeError("no further event during equilibration")
        equilibration = int(s.ints[NCOLL])
        # the quench: physical velocities, T = 1 exactly, R = 0, t = 0
        v = times_power_of_two(s.v, int(s.ints[EXP]))
        T = sum_squares(v) / (self.N * self.D)
        s.v[:] = v * (1.0 / math.sqrt(T))
        s.w[:] = 0.0
        s.ints[:] = [0, 0, 0, -1, -1, 0, 0]
        s.reals[:] = [0.0, math.inf, 0.0, 0.0, 0.0, 0.0]
        s.count[:] = 0
        s.counters[:] = 0
        s.counters[C.EQUILIBRATION] = equilibration
        self._begin()

    def _start_from(self, pos, vel, spin):
        s = self.state
        s.v[:] = vel
        s.w[:] = 0.0
        if self.rotating and spin is not None:
            s.w[:] = spin.reshape(s.w.shape)
        s.ints[:] = [0, 0, 0, -1, -1, 0, 0]
        s.reals[:] = [0.0, math.inf, 0.0, 0.0, 0.0, 0.0]
        self._begin()

    def _time(self) -> float:
        return float(self.state.reals[TIME])

    def _collisions(self) -> int:
        return int(self.state.ints[NCOLL])

    def _collisions_by_particle(self):
        return self.state.count.copy()

    def placeholder_positions(self) -> np.ndarray:
        """The first N sites of the scene's lattice, in order: distinct, inside the box, fixed;
        they mean nothing (DSMC has no positions)."""
        if self._positions is None:
            n = lattice_sites_per_side(self.D, self.N)
            idx = np.stack(np.unravel_index(np.arange(self.N), (n,) * self.D), axis=1)
            self._positions = (idx + 0.5) * (self.L / n)
            self._positions.setflags(write=False)
        return self._positions

    def _arrays_at(self, t: float):
        """Physical velocities and spins; positions: :meth:`placeholder_positions`."""
        s = self.state
        e = int(s.ints[EXP])
        vel = times_power_of_two(s.v, e)
        spin = times_power_of_two(s.w, e) if self.rotating else None
        return vel, spin, self.placeholder_positions()

    @property
    def exponent(self) -> int:
        """EXP: physical velocities and spins are the stored ones times 2^EXP."""
        return int(self.state.ints[EXP])
