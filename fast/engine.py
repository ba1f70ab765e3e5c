"""The fast event-driven engine: the reference's physics, numba-compiled scheduling.

One abstraction: :class:`FastEngine` owns the state of a run as flat structure-of-arrays
(positions, velocities and spins as (D, N) arrays) and advances it with the compiled event loop
of :mod:`fast.kernels`, chosen for the scene's effects.  Same scene in, same
:class:`~roughgas.trajectory.Trajectory` out as :mod:`reference.engine`, and the same order of
operations (equilibration, quench, event loop with samples); the two agree event for event.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np

import theory
from reference.initial import initial_positions_velocities
from reference.physics import collision_coefficients
from roughgas.scene import Scene
from roughgas.trajectory import Trajectory

from . import kernels as K

__all__ = ["FastEngine", "run", "STATE_ARRAYS", "COUNTER_NAMES"]

A_RADIUS = 0.5
#: target particles per cell (measured: roughgas bench; see README)
CELL_OCCUPANCY = float(__import__("os").environ.get("ROUGHGAS_CELL_OCCUPANCY", "0.2"))
COUNTER_NAMES = ["collisions", "cell_crossings", "repredictions", "partner_rescans",
                 "clamped_to_now", "elastic_by_contact_time"]
# (event-tree updates are not counted: 2 per collision plus 1 per crossing, re-prediction and
# partner rescan)
#: every array of the state of a run, event queue included (what a checkpoint holds)
STATE_ARRAYS = ("x", "v", "spin", "clock", "partner", "last", "img", "cell", "head", "nxt", "prv",
                "ev", "tpair", "ppair", "cpair", "kpair", "tcross", "ccross", "tt", "tw", "cnt",
                "ncoll", "now", "t_last")


class FastEngine:
    name = "fast"

    def __init__(self, scene: Scene, log_capacity: int = 0):
        self.scene = scene
        self.effects = scene.effects()
        D = self.D = scene.dimension
        N = self.N = scene.particles
        L = self.L = scene.box_length
        self.I = scene.q * A_RADIUS ** 2
        # Cells of side >= 1 diameter holding about CELL_OCCUPANCY particles: in a dilute gas
        # 1-diameter cells would make every free flight cross ~ (mean free path) cells.  The
        # cell size changes only the scheduling, never an event (contact times are canonical).
        n = N / L ** D
        width = max(1.0 + 1e-9, (CELL_OCCUPANCY / n) ** (1.0 / D))
        self.nside = int(math.floor(L / width))
        self.allpairs = self.nside < 3
        if self.allpairs:
            self.nside = 1
        self.w = L / self.nside
        self.variant = dict(dimension=D, rotation=self.effects.rotation,
                            contact_time_model=self.effects.contact_time_model,
                            all_pairs=self.allpairs, cells_per_side=self.nside)
        self.log_capacity = log_capacity
        self.compile_seconds = 0.0
        self.kern = K.build(D, self.effects.rotation, self.effects.contact_time_model, self.allpairs)
        self._alloc()

    # ---- state -------------------------------------------------------------------------------
    def _alloc(self):
        D, N = self.D, self.N
        i64, i32 = np.int64, np.int32  # indices and counters fit 32 bits (N < 2^31)
        self.x = np.zeros((D, N))
        self.v = np.zeros((D, N))
        ns = 1 if D == 2 else 3
        self.spin = np.zeros((ns, 0))        # allocated at the start, and only with rotation
        self.clock = np.zeros(N)
        self.partner = np.full(N, -1, i32)
        self.last = np.zeros(0)               # the t_c model's last collision times, if asked
        self.img = np.zeros((D, N), i32)
        self.cell = np.zeros((3, N), i32)
        self.head = np.full(self.nside ** D, -1, i32)
        self.nxt = np.full(N, -1, i32)
        self.prv = np.full(N, -1, i32)
        self.ev = np.zeros(N, i32)
        # the event queue: each particle's earliest pair event and next crossing, and the
        # tournament tree over them (2 N nodes)
        self.tpair = np.full(N, math.inf)
        self.ppair = np.full(N, -1, i32)
        self.cpair = np.zeros(N, i32)
        self.kpair = np.zeros(N, np.int8)
        self.tcross = np.full(N, math.inf)
        self.ccross = np.full(N, -1, np.int8)
        self.tt = np.full(2 * N, math.inf)
        self.tw = np.zeros(2 * N, i32)
        self.cnt = np.zeros(K.N_COUNTERS, i64)
        self.ncoll = np.zeros(1, i64)
        self.now = np.zeros(1)
        self.t_last = np.full(1, -math.inf)
        self.no_log = (np.zeros(0, i64), np.zeros(0, i64), np.zeros(0))
        self.log = self.no_log
        sc = self.scene
        self.coef = np.array([collision_coefficients(sc.restitution, sc.tangential_restitution, sc.q, A_RADIUS),
                              collision_coefficients(1.0, -1.0, sc.q, A_RADIUS)])

    def _queue(self):
        return (self.ev, self.tpair, self.ppair, self.cpair, self.kpair, self.tcross, self.ccross,
                self.tt, self.tw)

    def _predict_all(self):
        if not self.allpairs:
            K.build_cells(self.x, self.w, self.nside, self.cell, self.head, self.nxt, self.prv, self.img)
        self.tcross[:] = math.inf
        self.kern[1](self.now[0], self.x, self.v, self.clock, self.partner, self.img, self.cell,
                     self.head, self.nxt, self.nside, self.w, self.L, *self._queue())

    def _advance(self, t_limit: float, max_coll: int, coef, tc: float) -> int:
        """Events with time < t_limit until max_coll collisions; returns the kernel's status."""
        return self.kern[0](t_limit, max_coll, self.now, self.x, self.v, self.spin, self.clock,
                            self.partner, self.last, self.img, self.cell, self.head, self.nxt,
                            self.prv, self.nside, self.w, self.L, coef, tc, *self._queue(),
                            self.cnt, *self.log, self.ncoll, self.t_last)

    # ---- the run ------------------------------------------------------------------------------
    def start(self):
        """Equilibration at r = 1, beta = -1 and the quench at t = 0 (as the reference)."""
        sc = self.scene
        pos, vel = initial_positions_velocities(sc)
        self.x[:] = pos.T
        self.v[:] = vel.T
        # The compiled kernel reads spins and the t_c clocks from the first collision on.  In the
        # equilibration (beta = -1, t_c = 0) eta = c_w = 0, so the rough rule gives bitwise the
        # smooth one (x + 0 y = x) and leaves the spins at 0; the t_c rule never fires (last <= t).
        if self.effects.rotation:
            self.spin = np.zeros((1 if self.D == 2 else 3, self.N))
        if self.effects.contact_time_model:
            self.last = np.full(self.N, -math.inf)
        c0 = _time.perf_counter()
        self._predict_all()
        elastic = np.array([self.coef[1], self.coef[1]])
        self._advance(-math.inf, 0, elastic, 0.0)  # compiles (or loads) the event loop
        self.compile_seconds = _time.perf_counter() - c0
        target = int(round(sc.equilibration * self.N / 2))
        if target > 0:
            st = self._advance(math.inf, target, elastic, 0.0)
            if st == K.NO_EVENTS:
                raise RuntimeError("no further event during equilibration")
        self.equilibration_collisions = int(self.ncoll[0])
        K.quench_positions(self.x, self.v, self.clock, self.now[0], self.L)
        self.clock[:] = 0.0
        self.now[0] = 0.0
        self.t_last[0] = 0.0
        self.ncoll[0] = 0
        self.cnt[:] = 0
        T = K.sum_squares_soa(self.v) / (self.N * self.D)
        self.v *= 1.0 / math.sqrt(T)
        if self.effects.rotation:
            self.spin[:] = 0.0
        if self.effects.contact_time_model:
            self.last[:] = -math.inf
        self._predict_all()
        if self.log_capacity:
            self.log = (np.zeros(self.log_capacity, np.int64), np.zeros(self.log_capacity, np.int64),
                        np.zeros(self.log_capacity))

    def start_from(self, pos, vel, spin=None):
        """Start at t = 0 from a given state (no equilibration, no quench), after checking it:
        for hard cases and tests.  pos, vel: (N, D); spin: (N,) in 2D, (N, 3) in 3D."""
        from reference.initial import check_state
        check_state(self.L, pos, vel, spin)
        self.tau_per_t = theory.tau_from_t(self.D, self.scene.volume_fraction, 1.0)
        self.x[:] = np.asarray(pos, float).T
        self.v[:] = np.asarray(vel, float).T
        if self.effects.rotation:
            s = np.zeros((self.N, 1 if self.D == 2 else 3)) if spin is None else np.asarray(spin, float)
            self.spin = np.ascontiguousarray(s.reshape(self.N, -1).T)
        if self.effects.contact_time_model:
            self.last = np.full(self.N, -math.inf)
        self.equilibration_collisions = 0
        self.now[0] = 0.0
        self.t_last[0] = 0.0
        self._predict_all()
        if self.log_capacity:
            self.log = (np.zeros(self.log_capacity, np.int64), np.zeros(self.log_capacity, np.int64),
                        np.zeros(self.log_capacity))

    def state_nbytes(self) -> int:
        """Bytes of every array of the state, the event queue included."""
        return sum(getattr(self, n).nbytes for n in STATE_ARRAYS)

    def temperatures(self):
        T = K.sum_squares_soa(self.v) / (self.N * self.D)
        R = 0.0
        if self.effects.rotation:
            R = self.I * K.sum_squares_soa(self.spin) / (self.N * (2 * self.D - 3))
        return T, R

    def sample(self, t: float) -> list:
        T, R = self.temperatures()
        row = [t, self.tau_per_t * t, T, R, 2.0 * float(self.ncoll[0]) / self.N]
        if "kurtosis" in self.effects.observables:
            v2 = K.sum_squares_soa(self.v)
            row.append(self.N * K.sum_fourth_soa(self.v) / (v2 * v2))
        return row

    def event_log(self):
        """(lower index, higher index, time) of the logged collisions."""
        n = min(int(self.ncoll[0]), self.log_capacity)
        return list(zip(self.log[0][:n].tolist(), self.log[1][:n].tolist(), self.log[2][:n].tolist()))

    def run(self) -> Trajectory:
        """Run the scene: the order of operations of :class:`roughgas.runner.Runner` (start, then
        sample by sample in chunks of collisions, which change no event)."""
        from roughgas.runner import Runner
        return Runner(self.scene, engine=self).run()


def run(scene: Scene, log_capacity: int = 0) -> Trajectory:
    """Run a scene with the fast engine."""
    return FastEngine(scene, log_capacity).run()
