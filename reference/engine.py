"""The reference event-driven engine: the executable specification of a run.

One abstraction: :class:`ReferenceEngine` owns the complete :class:`State` of N rough hard
disks or spheres in a periodic box and advances it from collision to collision (Sec. IV and
App. B of the paper).  It is written to be obviously right, not fast: every particle keeps its
own next event, found against *all* other particles at once with numpy.

Order of operations of a run (driven by :class:`roughgas.runner.Runner`, through the engine
interface of :mod:`roughgas.core.engine`):

1. initial state (:mod:`roughgas.core.initial`), then ``scene.equilibration`` collisions per
   particle with r = 1, beta = -1 (smooth, elastic);
2. the quench at t = 0: every particle advanced to the time of the last equilibration
   collision, clocks set to 0, velocities rescaled to T = 1 exactly, spins set to 0
   (T(0) = 1, R(0) = 0);
3. the event loop: take the earliest event (ties broken by the lower, then the higher particle
   index); record every sample time before it (velocities are constant between events);
   stop if it lies beyond ``stop.time``; carry it out; stop on ``stop.collisions_per_particle``
   (after the collision) or ``stop.temperature`` (at a sample);
4. re-predict: the two particles against all, every particle whose predicted partner was one of
   them against all (all these at once, :meth:`ReferenceEngine._rows`), and every other
   particle against the two.

Delayed update (App. B): a particle's stored position is valid at its own clock, the time of
its last collision; positions and clocks change only in collisions.  Contact times come from
:mod:`roughgas.core.physics` and depend only on the two particles' stored states.  A pair is
predicted at the minimum image as seen at the time of prediction; since every other image is at
least L/2 away, that prediction is exact up to the horizon (L/2 - 1)/|v_ij|, and if it finds no
contact before then, a re-prediction of the pair is scheduled at the horizon.  This keeps tiny
boxes (N = 2) exact.

Units: :mod:`roughgas.core.units` (m = 1, 2a = 1, T_tr(0) = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import physics
from ..core.engine import COUNTERS, C, Engine, Status
from ..core.initial import initial_positions_velocities
from ..core.observables import sum_squares
from ..core.units import RADIUS, moment_of_inertia

__all__ = ["State", "ReferenceEngine", "collide"]

INF = math.inf


def collide(rhat, v1, v2, w1, w2, r, beta, q, a=RADIUS):
    """Eqs. (1)-(4) for one pair, m = 1: returns (v1', v2', w1', w2').

    ``rhat`` is the unit vector from particle 2 to particle 1; in 2D the spins are floats, in
    3D 3-vectors.  Inputs may also be arrays of pairs (leading axis), for Monte Carlo checks."""
    cn, eta, cw = physics.collision_coefficients(r, beta, q, a)
    n = np.asarray(rhat, float)
    v1 = np.asarray(v1, float)
    v2 = np.asarray(v2, float)
    if n.shape[-1] == 2:
        out = physics.collide_2d(n[..., 0], n[..., 1], v1[..., 0], v1[..., 1], v2[..., 0],
                                 v2[..., 1], np.asarray(w1, float), np.asarray(w2, float),
                                 cn, eta, cw, a)
        v1n = np.stack(out[0:2], axis=-1)
        v2n = np.stack(out[2:4], axis=-1)
        w1n, w2n = out[4], out[5]
        if np.ndim(w1n) == 0:
            w1n, w2n = float(w1n), float(w2n)
        return v1n, v2n, w1n, w2n
    if n.shape[-1] != 3:
        raise ValueError(f"rhat must have 2 or 3 components, got shape {n.shape}")
    w1 = np.asarray(w1, float)
    w2 = np.asarray(w2, float)
    out = physics.collide_3d(*(n[..., k] for k in range(3)), *(v1[..., k] for k in range(3)),
                             *(v2[..., k] for k in range(3)), *(w1[..., k] for k in range(3)),
                             *(w2[..., k] for k in range(3)), cn, eta, cw, a)
    return (np.stack(out[0:3], -1), np.stack(out[3:6], -1), np.stack(out[6:9], -1),
            np.stack(out[9:12], -1))


@dataclass
class State:
    """Everything that evolves.  pos[i] is valid at clock[i] and lies in [0, L)^D."""
    time: float                     # time of the last event
    pos: np.ndarray                 # (N, D)
    vel: np.ndarray                 # (N, D)
    spin: np.ndarray | None         # (N,) in 2D, (N, 3) in 3D; None without rotation
    clock: np.ndarray               # (N,) time of the last collision (delayed update)
    partner: np.ndarray             # (N,) last collision partner, -1 for none
    last_collision: np.ndarray | None  # (N,) for the t_c model; None without it
    next_time: np.ndarray           # (N,) the event table: each particle's earliest event,
    next_partner: np.ndarray        # (N,) with whom,
    next_contact: np.ndarray        # (N,) and whether it is a contact (else a horizon)
    t_last_collision: float         # a collision is never carried out before the last one
    collisions: int                 # pair collisions since the quench
    collision_count: np.ndarray     # (N,) collisions of each particle since the start
    counters: np.ndarray            # (len(COUNTERS),) see roughgas.core.engine.COUNTERS


class ReferenceEngine(Engine):
    """Owns the state and the per-particle event table of one run."""

    name = "reference"

    def __init__(self, scene, log_capacity: int = 0):
        super().__init__(scene, log_capacity)
        self.I = moment_of_inertia(scene.q)
        self._cooling = False           # False in the equilibration: smooth, elastic, no t_c
        self._counter = None if self.law.counter is None else COUNTERS.index(self.law.counter)
        self._log: list[tuple[int, int, float]] = []

    def _allocate(self) -> State:
        N, D = self.N, self.D
        return State(time=0.0, pos=np.zeros((N, D)), vel=np.zeros((N, D)),
                     spin=(np.zeros(N) if D == 2 else np.zeros((N, 3))) if self.effects.rotation else None,
                     clock=np.zeros(N), partner=np.full(N, -1, dtype=np.int64),
                     last_collision=np.full(N, -INF) if self.effects.contact_time_model else None,
                     next_time=np.full(N, INF), next_partner=np.full(N, -1, dtype=np.int64),
                     next_contact=np.zeros(N, dtype=bool), t_last_collision=-INF, collisions=0,
                     collision_count=np.zeros(N, dtype=np.int64),
                     counters=np.zeros(len(COUNTERS), dtype=np.int64))

    # ---- prediction ---------------------------------------------------------------------------
    #: particles predicted against all in one numpy pass: at most 64, and at most 2^13 / N so
    #: that its arrays (rows times N times D numbers) stay in the L2 cache.  For a few hundred
    #: particles numpy's per-call overhead, not the arithmetic, is what one row at a time
    #: costs: the 3D dilute cross-check (N = 400) took 147 s one row at a time, 52.5 s in
    #: passes of at most 2^16 elements and 45.7 s of 2^13 (measured on one machine)
    ROWS_AT_ONCE = 64
    ELEMENTS_AT_ONCE = 2 ** 13

    def _rows(self, s: State, ks):
        """Earliest event of each particle k in ks against every other particle, all at once:
        (times, is_contact), each of shape (len(ks), N); row r is that of particle ks[r] (the
        same numbers, bit for bit, as one row at a time: every element is computed by the same
        operations)."""
        ks = np.asarray(ks, dtype=np.int64)
        pos_now = s.pos + s.vel * (s.time - s.clock)[:, None]
        shift = physics.image_shifts(pos_now[ks, None, :] - pos_now, self.L)
        skip = (s.partner == ks[:, None]) & (s.partner[ks, None] == np.arange(self.N))
        t, dv2 = physics.contact_times(s.pos[ks, None, :], s.vel[ks, None, :], s.clock[ks, None],
                                       s.pos, s.vel, s.clock, shift, skip)
        with np.errstate(divide="ignore"):
            horizon = s.time + (0.5 * self.L - 1.0) / np.sqrt(dv2)
        contact = t <= horizon
        t = np.where(contact, t, horizon)
        own = np.arange(len(ks))
        t[own, ks] = INF
        contact[own, ks] = False
        return t, contact

    def _set_row(self, s: State, i, t, contact):
        j = int(np.argmin(t))  # ties: the lowest partner index
        s.next_time[i], s.next_partner[i], s.next_contact[i] = t[j], j, contact[j]

    def _predict(self, s: State, ks):
        """Every particle of ks against all, into the event table, in passes of
        ROWS_AT_ONCE (fewer for large N); returns {k: (times, is_contact)}."""
        rows = {}
        at_once = max(1, min(self.ROWS_AT_ONCE, self.ELEMENTS_AT_ONCE // self.N))
        for start in range(0, len(ks), at_once):
            block = ks[start:start + at_once]
            t, c = self._rows(s, block)
            for r, k in enumerate(block):
                rows[k] = (t[r], c[r])
                self._set_row(s, k, t[r], c[r])
        return rows

    def _predict_all(self, s: State):
        s.next_time[:] = INF
        s.next_partner[:] = -1
        s.next_contact[:] = False
        self._predict(s, list(range(self.N)))

    def _repredict_after(self, s: State, i: int, j: int):
        """After the event of i and j (a collision, or their horizon): the two, and every
        particle whose predicted partner was one of them, against all; then every other
        particle against the two (pair times are symmetric bit for bit)."""
        stale = np.flatnonzero((s.next_partner == i) | (s.next_partner == j))
        ks = [i, j] + [int(k) for k in stale if k != i and k != j]
        rows = self._predict(s, ks)
        for m in (i, j):
            t, c = rows[m]
            better = (t < s.next_time) | ((t == s.next_time) & (m < s.next_partner))
            better[ks] = False
            s.next_time[better] = t[better]
            s.next_partner[better] = m
            s.next_contact[better] = c[better]

    # ---- one collision ------------------------------------------------------------------------
    def _collide(self, s: State, i: int, j: int, t: float):
        L = self.L
        xi = np.array([physics.advance(s.pos[i, d], s.vel[i, d], t - s.clock[i], L) for d in range(self.D)])
        xj = np.array([physics.advance(s.pos[j, d], s.vel[j, d], t - s.clock[j], L) for d in range(self.D)])
        dr = [xi[d] - xj[d] for d in range(self.D)]
        dr = [dr[d] + physics.image_shift(dr[d], L) for d in range(self.D)]  # |dr| = 1 < L/2
        norm2 = dr[0] * dr[0] + dr[1] * dr[1]
        if self.D == 3:
            norm2 = norm2 + dr[2] * dr[2]
        norm = math.sqrt(norm2)
        n = [x / norm for x in dr]
        # the scene's law after the quench; the elastic smooth law in the equilibration and,
        # with the t_c model, when one of the two collided less than t_c ago (Sec. IV)
        row = 0 if self._cooling else 1
        if self._cooling and s.last_collision is not None and (
                t - s.last_collision[i] < self.scene.contact_time or
                t - s.last_collision[j] < self.scene.contact_time):
            # the age t - last is exact for close times; last > t - t_c is not: at t ~ 1e14,
            # t - t_c rounds to t and the model would silently switch off
            row = 1
            s.counters[C.TC] += 1
        coef = self.coefficients[row]
        vi, vj = s.vel[i], s.vel[j]
        rotating = self._cooling and s.spin is not None
        collide_fn = self.law.function(self.D, rotating)
        if not rotating:
            out = collide_fn(*n, *vi, *vj, coef[0])
            s.vel[i], s.vel[j] = out[:self.D], out[self.D:]
        elif self.D == 2:
            out = collide_fn(n[0], n[1], vi[0], vi[1], vj[0], vj[1], s.spin[i], s.spin[j],
                             *coef, RADIUS)
            s.vel[i], s.vel[j] = out[0:2], out[2:4]
            s.spin[i], s.spin[j] = out[4], out[5]
        else:
            out = collide_fn(*n, *vi, *vj, *s.spin[i], *s.spin[j], *coef, RADIUS)
            s.vel[i], s.vel[j] = out[0:3], out[3:6]
            s.spin[i], s.spin[j] = out[6:9], out[9:12]
        if rotating and self._counter is not None:
            # the law's counted collisions (Coulomb friction: the contact slid), its last value
            s.counters[self._counter] += out[-1]
        s.pos[i], s.pos[j] = xi, xj
        s.clock[i] = s.clock[j] = t
        s.partner[i], s.partner[j] = j, i
        if s.last_collision is not None and self._cooling:
            s.last_collision[i] = s.last_collision[j] = t
        s.time = t
        s.collision_count[i] += 1
        s.collision_count[j] += 1
        if self._cooling and len(self._log) < self.log_capacity:
            self._log.append((min(i, j), max(i, j), t))

    def _step(self, s: State) -> bool:
        """Carry out the next event; True if it was a collision."""
        k = int(np.argmin(s.next_time))
        i, j, t, contact = k, int(s.next_partner[k]), float(s.next_time[k]), bool(s.next_contact[k])
        if t < s.t_last_collision:  # predicted a hair in the past by round-off
            t = s.t_last_collision
            s.counters[C.CLAMPED] += 1
        if not contact:
            s.time = t
            s.counters[C.REPREDICTIONS] += 1
            self._repredict_after(s, i, j)
            return False
        self._collide(s, i, j, t)
        s.t_last_collision = t
        self._repredict_after(s, i, j)
        return True

    # ---- the engine interface -----------------------------------------------------------------
    def _advance(self, t_limit: float, max_collisions: int) -> Status:
        s = self.state
        while True:
            t = float(np.min(s.next_time))
            if t == INF:
                return Status.NO_EVENTS
            if not (t < t_limit):
                return Status.REACHED_TIME
            if self._step(s):
                if self._cooling:
                    s.collisions += 1
                    s.counters[C.COLLISIONS] += 1
                if s.collisions >= max_collisions:
                    return Status.REACHED_COLLISIONS

    def _equilibrate(self, s: State):
        """Elastic smooth collisions (r = 1, beta = -1), then the quench at t = 0."""
        target = int(round(self.scene.equilibration * self.N / 2))
        self._predict_all(s)
        done = 0
        while done < target:
            if not math.isfinite(float(np.min(s.next_time))):
                raise RuntimeError("no further event during equilibration")
            if self._step(s):
                done += 1
        L = self.L
        for i in range(self.N):
            s.pos[i] = [physics.advance(s.pos[i, d], s.vel[i, d], s.time - s.clock[i], L)
                        for d in range(self.D)]
        s.clock[:] = 0.0
        s.time = 0.0
        s.t_last_collision = 0.0
        s.collisions = 0
        s.collision_count[:] = 0
        s.counters[:] = 0
        s.counters[C.EQUILIBRATION] = done
        T = sum_squares(s.vel) / (self.N * self.D)
        s.vel *= 1.0 / math.sqrt(T)

    def _start(self):
        s = self.state
        s.pos[:], s.vel[:] = initial_positions_velocities(self.scene)
        self._cooling = False
        self._equilibrate(s)
        self._cooling = True
        self._predict_all(s)

    def _start_from(self, pos, vel, spin):
        s = self.state
        s.pos[:] = pos
        s.vel[:] = vel
        if s.spin is not None and spin is not None:
            s.spin[:] = spin.reshape(s.spin.shape)
        s.t_last_collision = 0.0
        self._cooling = True
        self._predict_all(s)

    def _restored(self):
        self._cooling = True

    def _time(self) -> float:
        return float(self.state.time)

    def _collisions(self) -> int:
        return int(self.state.collisions)

    def _collisions_by_particle(self):
        return self.state.collision_count.copy()

    def _arrays_at(self, t: float):
        s = self.state
        spin = None if s.spin is None else s.spin.reshape(self.N, -1).copy()
        return s.vel.copy(), spin, self.positions(t)

    # ---- conveniences for tests and hard cases ------------------------------------------------
    def step(self) -> bool:
        """Carry out the next event of the cooling run; True if it was a collision."""
        s = self.state
        if self._step(s):
            s.collisions += 1
            s.counters[C.COLLISIONS] += 1
            return True
        return False

    def event_log(self):
        """(lower index, higher index, time) of the first log_capacity collisions."""
        return list(self._log)

    def reverse(self):
        """Time reversal: advance every particle to now, reverse velocities and spins, forget
        the last partners (the pair that just touched now approaches), re-predict."""
        s = self.state
        for i in range(self.N):
            s.pos[i] = [physics.advance(s.pos[i, d], s.vel[i, d], s.time - s.clock[i], self.L)
                        for d in range(self.D)]
        s.clock[:] = s.time
        s.t_last_collision = s.time
        s.vel *= -1.0
        if s.spin is not None:
            s.spin *= -1.0
        s.partner[:] = -1
        self._predict_all(s)

    def positions(self, t: float | None = None) -> np.ndarray:
        """All positions at time t (default: now), folded into the box."""
        s = self.state
        t = s.time if t is None else t
        return np.mod(s.pos + s.vel * (t - s.clock)[:, None], self.L)
