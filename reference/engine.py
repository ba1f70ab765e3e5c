"""The reference event-driven engine: the executable specification of a run.

One abstraction: :class:`ReferenceEngine` owns the complete :class:`State` of N rough hard
disks or spheres in a periodic box and advances it from collision to collision (Sec. IV and
App. B of the paper).  It is written to be obviously right, not fast: every particle keeps its
own next event, found against *all* other particles at once with numpy.

Order of operations of :meth:`ReferenceEngine.run`:

1. initial state (:mod:`reference.initial`), then ``scene.equilibration`` collisions per
   particle with r = 1, beta = -1 (smooth, elastic);
2. the quench at t = 0: every particle advanced to the time of the last equilibration
   collision, clocks set to 0, velocities rescaled to T = 1 exactly, spins set to 0
   (T(0) = 1, R(0) = 0);
3. the event loop: take the earliest event (ties broken by the lower, then the higher particle
   index); record every sample time before it (velocities are constant between events);
   stop if it lies beyond ``stop.time``; carry it out; stop on ``stop.collisions_per_particle``
   (after the collision) or ``stop.temperature`` (at a sample);
4. re-predict: the two particles against all, every particle whose predicted partner was one of
   them against all, and every other particle against the two.

Delayed update (App. B): a particle's stored position is valid at its own clock, the time of
its last collision; positions and clocks change only in collisions.  Contact times come from
:mod:`reference.physics` and depend only on the two particles' stored states.  A pair is
predicted at the minimum image as seen at the time of prediction; since every other image is at
least L/2 away, that prediction is exact up to the horizon (L/2 - 1)/|v_ij|, and if it finds no
contact before then, a re-prediction of the pair is scheduled at the horizon.  This keeps tiny
boxes (N = 2) exact.

Units: see README ("Units"): m = 1, 2a = 1, T_tr(0) = 1.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np
import pandas as pd

import theory
from roughgas.scene import Scene
from roughgas.trajectory import BASE_COLUMNS, Trajectory, versions

from . import physics
from .initial import initial_positions_velocities

__all__ = ["State", "ReferenceEngine", "run", "collide"]

A_RADIUS = 0.5
INF = math.inf


def collide(rhat, v1, v2, w1, w2, r, beta, q, a=A_RADIUS):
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
    time: float
    pos: np.ndarray                 # (N, D)
    vel: np.ndarray                 # (N, D)
    spin: np.ndarray | None         # (N,) in 2D, (N, 3) in 3D; None without rotation
    clock: np.ndarray               # (N,) time of the last collision (delayed update)
    partner: np.ndarray             # (N,) last collision partner, -1 for none
    last_collision: np.ndarray | None  # (N,) for the t_c model; None without it
    collisions: int = 0             # pair collisions since the quench


class ReferenceEngine:
    """Owns the state and the per-particle event table of one run."""

    name = "reference"

    def __init__(self, scene: Scene):
        self.scene = scene
        self.effects = scene.effects()
        self.D = scene.dimension
        self.N = scene.particles
        self.L = scene.box_length
        self.I = scene.q * A_RADIUS ** 2
        self.counters = {"collisions": 0, "equilibration_collisions": 0, "repredictions": 0,
                         "elastic_by_contact_time": 0, "clamped_to_now": 0}
        self.event_log: list[tuple[int, int, float]] | None = None

    # ---- prediction ---------------------------------------------------------------------------
    def _row(self, s: State, i: int):
        """Earliest event of particle i against every other particle: (times, is_contact)."""
        pos_now = s.pos + s.vel * (s.time - s.clock)[:, None]
        shift = physics.image_shifts(pos_now[i] - pos_now, self.L)
        skip = (s.partner == i) & (s.partner[i] == np.arange(self.N))
        t, dv2 = physics.contact_times(s.pos[i], s.vel[i], np.full(self.N, s.clock[i]), s.pos,
                                       s.vel, s.clock, shift, skip)
        with np.errstate(divide="ignore"):
            horizon = s.time + (0.5 * self.L - 1.0) / np.sqrt(dv2)
        contact = t <= horizon
        t = np.where(contact, t, horizon)
        t[i] = INF
        contact[i] = False
        return t, contact

    def _set_row(self, i, t, contact):
        j = int(np.argmin(t))  # ties: the lowest partner index
        self.next_time[i], self.next_partner[i], self.next_contact[i] = t[j], j, contact[j]

    def _predict_all(self, s: State):
        self.next_time = np.full(self.N, INF)
        self.next_partner = np.full(self.N, -1, dtype=np.int64)
        self.next_contact = np.zeros(self.N, dtype=bool)
        for i in range(self.N):
            self._set_row(i, *self._row(s, i))

    def _repredict_after(self, s: State, i: int, j: int):
        rows = {i: self._row(s, i), j: self._row(s, j)}
        stale = np.flatnonzero((self.next_partner == i) | (self.next_partner == j))
        for k in stale:
            if k not in rows:
                rows[int(k)] = self._row(s, int(k))
        for k, (t, c) in rows.items():
            self._set_row(k, t, c)
        # every other particle against i and j (pair times are symmetric bit for bit)
        for m in (i, j):
            t, c = rows[m]
            better = (t < self.next_time) | ((t == self.next_time) & (m < self.next_partner))
            better[list(rows)] = False
            self.next_time[better] = t[better]
            self.next_partner[better] = m
            self.next_contact[better] = c[better]

    # ---- one collision ------------------------------------------------------------------------
    def _collide(self, s: State, i: int, j: int, t: float, r: float, beta: float):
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
        tc_rule = s.last_collision is not None and (  # the t_c model exists after the quench
            s.last_collision[i] > t - self.scene.contact_time or
            s.last_collision[j] > t - self.scene.contact_time)
        if tc_rule:
            r, beta = 1.0, -1.0
            self.counters["elastic_by_contact_time"] += 1
        cn, eta, cw = physics.collision_coefficients(r, beta, self.scene.q, A_RADIUS)
        vi, vj = s.vel[i], s.vel[j]
        if s.spin is None:
            if self.D == 2:
                out = physics.collide_smooth_2d(n[0], n[1], vi[0], vi[1], vj[0], vj[1], cn)
            else:
                out = physics.collide_smooth_3d(*n, *vi, *vj, cn)
            s.vel[i], s.vel[j] = out[:self.D], out[self.D:]
        elif self.D == 2:
            out = physics.collide_2d(n[0], n[1], vi[0], vi[1], vj[0], vj[1], s.spin[i], s.spin[j],
                                     cn, eta, cw, A_RADIUS)
            s.vel[i], s.vel[j] = out[0:2], out[2:4]
            s.spin[i], s.spin[j] = out[4], out[5]
        else:
            out = physics.collide_3d(*n, *vi, *vj, *s.spin[i], *s.spin[j], cn, eta, cw, A_RADIUS)
            s.vel[i], s.vel[j] = out[0:3], out[3:6]
            s.spin[i], s.spin[j] = out[6:9], out[9:12]
        s.pos[i], s.pos[j] = xi, xj
        s.clock[i] = s.clock[j] = t
        s.partner[i], s.partner[j] = j, i
        if s.last_collision is not None:
            s.last_collision[i] = s.last_collision[j] = t
        s.time = t
        if self.event_log is not None:
            self.event_log.append((min(i, j), max(i, j), t))

    def _next_event(self, s: State):
        k = int(np.argmin(self.next_time))
        return k, int(self.next_partner[k]), float(self.next_time[k]), bool(self.next_contact[k])

    def _step(self, s: State, r, beta) -> bool:
        """Carry out the next event; True if it was a collision."""
        i, j, t, contact = self._next_event(s)
        if not math.isfinite(t):
            raise RuntimeError("no further event: every pair recedes forever (check the scene)")
        if t < self.t_last_collision:  # predicted a hair in the past by round-off
            t = self.t_last_collision
            self.counters["clamped_to_now"] += 1
        if not contact:
            s.time = t
            self.counters["repredictions"] += 1
            self._repredict_after(s, i, j)
            return False
        self._collide(s, i, j, t, r, beta)
        self.t_last_collision = t
        self._repredict_after(s, i, j)
        return True

    # ---- observables --------------------------------------------------------------------------
    def temperatures(self, s: State):
        """T = T_tr = sum v^2 / (N D) and R = T_rot = I sum w^2 / (N (2D - 3))."""
        T = physics.sum_squares(s.vel) / (self.N * self.D)
        R = 0.0 if s.spin is None else self.I * physics.sum_squares(s.spin) / (self.N * (2 * self.D - 3))
        return T, R

    def sample(self, s: State, t: float) -> list[float]:
        T, R = self.temperatures(s)
        row = [t, self.tau_per_t * t, T, R, 2.0 * s.collisions / self.N]
        if "kurtosis" in self.effects.observables:
            v2 = physics.sum_squares(s.vel)
            row.append(self.N * physics.sum_fourth_of_norms(s.vel) / (v2 * v2))
        return row

    # ---- the run ------------------------------------------------------------------------------
    def initial_state(self) -> State:
        pos, vel = initial_positions_velocities(self.scene)
        N = self.N
        return State(time=0.0, pos=pos, vel=vel, spin=None, clock=np.zeros(N),
                     partner=np.full(N, -1, dtype=np.int64), last_collision=None)

    def equilibrate(self, s: State) -> State:
        """Elastic smooth collisions (r = 1, beta = -1), then the quench at t = 0."""
        target = int(round(self.scene.equilibration * self.N / 2))
        self.t_last_collision = -INF
        self._predict_all(s)
        done = 0
        while done < target:
            if self._step(s, 1.0, -1.0):
                done += 1
        self.counters["equilibration_collisions"] = done
        L = self.L
        for i in range(self.N):
            s.pos[i] = [physics.advance(s.pos[i, d], s.vel[i, d], s.time - s.clock[i], L)
                        for d in range(self.D)]
        s.clock[:] = 0.0
        s.time = 0.0
        self.t_last_collision = 0.0
        s.collisions = 0
        T, _ = self.temperatures(s)
        s.vel *= 1.0 / math.sqrt(T)
        if self.effects.rotation:
            s.spin = np.zeros(self.N) if self.D == 2 else np.zeros((self.N, 3))
        if self.effects.contact_time_model:
            s.last_collision = np.full(self.N, -INF)
        return s

    def start(self, log_events: bool = False) -> State:
        """Steps 1-2 of the run: the equilibrated, quenched state at t = 0, events predicted."""
        sc = self.scene
        self.tau_per_t = theory.tau_from_t(sc.dimension, sc.volume_fraction, 1.0)
        s = self.equilibrate(self.initial_state())
        self.event_log = [] if log_events else None
        self.state = s
        self._predict_all(s)
        return s

    def start_from(self, pos, vel, spin=None, log_events: bool = False) -> State:
        """Start at t = 0 from a given state (no equilibration, no quench), after checking it."""
        from .initial import check_state
        check_state(self.L, pos, vel, spin)
        sc = self.scene
        self.tau_per_t = theory.tau_from_t(sc.dimension, sc.volume_fraction, 1.0)
        N = self.N
        sp = None
        if self.effects.rotation:
            sp = np.zeros(N) if self.D == 2 else np.zeros((N, 3))
            if spin is not None:
                sp[:] = np.asarray(spin, float).reshape(sp.shape)
        s = State(time=0.0, pos=np.array(pos, float), vel=np.array(vel, float), spin=sp,
                  clock=np.zeros(N), partner=np.full(N, -1, dtype=np.int64),
                  last_collision=np.full(N, -INF) if self.effects.contact_time_model else None)
        self.t_last_collision = 0.0
        self.event_log = [] if log_events else None
        self.state = s
        self._predict_all(s)
        return s

    def step(self) -> bool:
        """Carry out the next event of the cooling run; True if it was a collision."""
        s = self.state
        if self._step(s, self.scene.restitution, self.scene.tangential_restitution):
            s.collisions += 1
            return True
        return False

    def reverse(self):
        """Time reversal: advance every particle to now, reverse velocities and spins, forget
        the last partners (the pair that just touched now approaches), re-predict."""
        s = self.state
        for i in range(self.N):
            s.pos[i] = [physics.advance(s.pos[i, d], s.vel[i, d], s.time - s.clock[i], self.L)
                        for d in range(self.D)]
        s.clock[:] = s.time
        self.t_last_collision = s.time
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

    def run(self, log_events: bool = False) -> Trajectory:
        wall0 = _time.perf_counter()
        sc = self.scene
        s = self.start(log_events)
        times = sc.sample_times()
        rows, k = [], 0
        n_stop = sc.stop.collisions_per_particle * self.N / 2.0
        stopped = "time"
        while True:
            t_next = float(np.min(self.next_time))
            while k < len(times) and times[k] <= t_next:
                rows.append(self.sample(s, times[k]))
                k += 1
                if rows[-1][2] <= sc.stop.temperature:
                    stopped = "temperature"
                    break
            if stopped == "temperature" or k == len(times):
                break
            if self.step() and s.collisions >= n_stop:
                stopped = "collisions_per_particle"
                break
        self.counters["collisions"] = s.collisions
        columns = list(BASE_COLUMNS) + list(sc.observables)
        meta = {"engine": self.name, "seed": sc.seed, "effects": self.effects.as_dict(),
                "stopped_by": stopped, "counters": dict(self.counters),
                "final_time": s.time, "wall_seconds": _time.perf_counter() - wall0,
                **versions()}
        return Trajectory(pd.DataFrame(rows, columns=columns), sc, meta)


def run(scene: Scene, log_events: bool = False) -> Trajectory:
    """Run a scene with the reference engine."""
    return ReferenceEngine(scene).run(log_events=log_events)
