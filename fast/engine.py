"""The fast event-driven engine: the reference's physics, numba-compiled scheduling.

One abstraction: :class:`FastEngine` implements the engine interface of
:mod:`roughgas.core.engine` over a :class:`FastState` of flat structure-of-arrays (positions,
velocities and spins as (D, N) arrays, linked cells, the event queue), advanced by the compiled
event loop of :mod:`.kernels` chosen for the scene's effects.  Same scene in, same events out
as :mod:`roughgas.reference`, in the same order of operations (equilibration, quench, event
loop); the two agree event for event, bit for bit.
"""
from __future__ import annotations

import math
import os
import time as _time
from dataclasses import dataclass

import numpy as np

from ..core.engine import C, Engine
from ..core.initial import initial_positions_velocities
from ..core.units import moment_of_inertia
from . import kernels as K

__all__ = ["FastEngine", "FastState", "CELL_OCCUPANCY"]

#: target particles per cell (measured: roughgas bench; see README)
CELL_OCCUPANCY = float(os.environ.get("ROUGHGAS_CELL_OCCUPANCY", "0.2"))


def aligned(n: int, dtype, fill, align: int = 64) -> np.ndarray:
    """A 1-D array of n entries whose data start on an align-byte boundary (a particle record
    then lies in one cache line)."""
    dtype = np.dtype(dtype)
    buf = np.empty(n * dtype.itemsize + align, np.uint8)
    off = (-buf.ctypes.data) % align
    a = buf[off:off + n * dtype.itemsize].view(dtype)
    a[:] = fill
    return a


@dataclass
class FastState:
    """Every array of a run, event queue included (what a checkpoint holds).  i32 indices and
    counters fit (N < 2^31).  x, v, clock and img are views (D, N), (D, N), (N,), (D, N) of the
    packed arrays rec and imgs."""
    rec: np.ndarray      # (N K.R,) particle records: x (valid at the clock, in [0, L)), v, and
    #                      the clock (time of the particle's last collision, the delayed update)
    spin: np.ndarray     # (1 or 3, N) with rotation, else a size-0 placeholder never read
    partner: np.ndarray  # (N,) last partner, -1 for none
    last: np.ndarray     # (N,) the t_c model's last collision times, else size 0
    imgs: np.ndarray     # (N K.IR,) image counters of the cell bookkeeping
    cell: np.ndarray     # (3, N) cell coordinates
    head: np.ndarray     # (cells,) linked cells: first particle of each cell,
    nxt: np.ndarray      # (N,) next and
    prv: np.ndarray      # (N,) previous particle in its cell
    ev: np.ndarray       # (N,) collisions of each particle (lazy invalidation)
    tpair: np.ndarray    # (N,) earliest pair event: time,
    ppair: np.ndarray    # (N,) partner,
    cpair: np.ndarray    # (N,) the partner's ev at prediction,
    kpair: np.ndarray    # (N,) kind (collision or horizon)
    tcross: np.ndarray   # (N,) next cell crossing: time,
    ccross: np.ndarray   # (N,) code 2 d + (v > 0)
    tt: np.ndarray       # (2 N,) tournament tree: times,
    tw: np.ndarray       # (2 N,) particles
    counters: np.ndarray  # (len(COUNTERS),) int64
    ncoll: np.ndarray    # (1,) pair collisions since the quench
    now: np.ndarray      # (1,) time of the last event
    t_last: np.ndarray   # (1,) time of the last collision

    def _rows(self):
        return self.rec.reshape(-1, K.R)

    @property
    def x(self) -> np.ndarray:
        return self._rows()[:, K.XO:K.XO + self.img_dim].T

    @x.setter
    def x(self, value):
        self.x[...] = value

    @property
    def v(self) -> np.ndarray:
        return self._rows()[:, K.VO:K.VO + self.img_dim].T

    @v.setter
    def v(self, value):
        self.v[...] = value

    @property
    def clock(self) -> np.ndarray:
        return self._rows()[:, K.CO]

    @clock.setter
    def clock(self, value):
        self.clock[...] = value

    @property
    def img(self) -> np.ndarray:
        return self.imgs.reshape(-1, K.IR)[:, :self.img_dim].T

    @img.setter
    def img(self, value):
        self.img[...] = value

    @property
    def img_dim(self) -> int:
        """The dimension (the particle record does not say it): 1 spin component in 2D."""
        return 2 if self.spin.shape[0] == 1 else 3


class FastEngine(Engine):
    name = "fast"

    def __init__(self, scene, log_capacity: int = 0):
        D, N = scene.dimension, scene.particles
        L = scene.box_length
        # Cells of side >= 1 diameter holding about CELL_OCCUPANCY particles: in a dilute gas
        # 1-diameter cells would make every free flight cross ~ (mean free path) cells.  The
        # cell size changes only the scheduling, never an event (contact times are canonical).
        width = max(1.0 + 1e-9, (CELL_OCCUPANCY / (N / L ** D)) ** (1.0 / D))
        self.nside = int(math.floor(L / width))
        self.allpairs = self.nside < 3
        if self.allpairs:
            self.nside = 1
        self.w = L / self.nside
        super().__init__(scene, log_capacity)
        self.I = moment_of_inertia(scene.q)
        self.kern = K.build(D, self.effects.rotation, self.effects.contact_time_model,
                            self.allpairs, self.law.name)
        self.coef = np.array(self.coefficients)
        n = self.log_capacity
        self.log = (np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n))
        self._log_on = False

    def variant(self) -> dict:
        return {**super().variant(), "all_pairs": self.allpairs, "cells_per_side": self.nside}

    # ---- state -------------------------------------------------------------------------------
    def _allocate(self) -> FastState:
        D, N = self.D, self.N
        i64, i32 = np.int64, np.int32
        ns = 1 if D == 2 else 3
        return FastState(
            rec=aligned(N * K.R, np.float64, 0.0),
            spin=np.zeros((ns, N) if self.effects.rotation else (ns, 0)),
            partner=np.full(N, -1, i32),
            last=np.full(N if self.effects.contact_time_model else 0, -math.inf),
            imgs=aligned(N * K.IR, i32, 0), cell=np.zeros((3, N), i32),
            head=np.full(self.nside ** D, -1, i32), nxt=np.full(N, -1, i32),
            prv=np.full(N, -1, i32), ev=np.zeros(N, i32),
            tpair=np.full(N, math.inf), ppair=np.full(N, -1, i32), cpair=np.zeros(N, i32),
            kpair=np.zeros(N, np.int8), tcross=np.full(N, math.inf),
            ccross=np.full(N, -1, np.int8), tt=np.full(2 * N, math.inf),
            tw=np.zeros(2 * N, i32), counters=np.zeros(K.N_COUNTERS, i64),
            ncoll=np.zeros(1, i64), now=np.zeros(1), t_last=np.full(1, -math.inf))

    def _queue(self):
        s = self.state
        return (s.ev, s.tpair, s.ppair, s.cpair, s.kpair, s.tcross, s.ccross, s.tt, s.tw)

    def _predict_all(self):
        s = self.state
        if not self.allpairs:
            K.build_cells(s.x, self.w, self.nside, s.cell, s.head, s.nxt, s.prv, s.img)
        s.tcross[:] = math.inf
        self.kern.predict_all(s.now[0], s.rec, s.partner, s.imgs, s.cell, s.head,
                              s.nxt, self.nside, self.w, self.L, *self._queue())

    def _run_kernel(self, t_limit: float, max_coll: int, coef, tc: float) -> int:
        """Events with time < t_limit until max_coll collisions; returns the kernel's status."""
        s = self.state
        log = self.log if self._log_on else (self.log[0][:0], self.log[1][:0], self.log[2][:0])
        return self.kern.run_events(t_limit, max_coll, s.now, s.rec, s.spin,
                                    s.partner, s.last, s.imgs, s.cell, s.head, s.nxt, s.prv,
                                    self.nside, self.w, self.L, coef, tc, *self._queue(),
                                    s.counters, *log, s.ncoll, s.t_last)

    # ---- the engine interface -----------------------------------------------------------------
    def _advance(self, t_limit: float, max_collisions: int) -> int:
        return self._run_kernel(t_limit, max_collisions, self.coef, self.scene.contact_time)

    def _start(self):
        """Equilibration at r = 1, beta = -1 and the quench at t = 0 (as the reference)."""
        sc, s = self.scene, self.state
        pos, vel = initial_positions_velocities(sc)
        s.x[:] = pos.T
        s.v[:] = vel.T
        # The compiled kernel reads spins and the t_c clocks from the first collision on.  In the
        # equilibration (beta = -1, t_c = 0) eta = c_w = 0, so the rough rule gives bitwise the
        # smooth one (x + 0 y = x) and leaves the spins at 0; the t_c rule never fires (last <= t).
        c0 = _time.perf_counter()
        self._predict_all()
        elastic = np.array([self.coef[1], self.coef[1]])
        self._run_kernel(-math.inf, 0, elastic, 0.0)  # compiles (or loads) the event loop
        self.compile_seconds = _time.perf_counter() - c0
        target = int(round(sc.equilibration * self.N / 2))
        if target > 0:
            st = self._run_kernel(math.inf, target, elastic, 0.0)
            if st == K.NO_EVENTS:
                raise RuntimeError("no further event during equilibration")
        equilibration = int(s.ncoll[0])
        K.quench_positions(s.x, s.v, s.clock, s.now[0], self.L)
        s.clock[:] = 0.0
        s.now[0] = 0.0
        s.t_last[0] = 0.0
        s.ncoll[0] = 0
        s.counters[:] = 0
        s.counters[C.EQUILIBRATION] = equilibration
        T = K.sum_squares_soa(s.v) / (self.N * self.D)
        s.v *= 1.0 / math.sqrt(T)
        s.spin[:] = 0.0
        s.last[:] = -math.inf
        self._predict_all()
        self._log_on = True

    def _start_from(self, pos, vel, spin):
        s = self.state
        s.x[:] = pos.T
        s.v[:] = vel.T
        if self.effects.rotation and spin is not None:
            s.spin[:] = spin.reshape(self.N, -1).T
        s.now[0] = 0.0
        s.t_last[0] = 0.0
        self._predict_all()
        self._log_on = True

    def _restored(self):
        s = self.state
        # a restored state (a checkpoint, a copy) need not be aligned: the records back on
        # 64-byte boundaries (the values are copied as they are)
        for name in ("rec", "imgs"):
            a = getattr(s, name)
            if a.ctypes.data % 64:
                b = aligned(a.size, a.dtype, 0)
                b[:] = a
                setattr(s, name, b)
        self._log_on = True

    def _time(self) -> float:
        return float(self.state.now[0])

    def _collisions(self) -> int:
        return int(self.state.ncoll[0])

    def _collisions_by_particle(self):
        return self.state.ev.astype(np.int64)

    def _arrays_at(self, t: float):
        s = self.state
        vel = np.ascontiguousarray(s.v.T)
        spin = np.ascontiguousarray(s.spin.T) if self.effects.rotation else None
        pos = np.mod(s.x + s.v * (t - s.clock), self.L)
        pos[pos >= self.L] = 0.0
        return vel, spin, np.ascontiguousarray(pos.T)

    def event_log(self):
        """(lower index, higher index, time) of the first log_capacity collisions."""
        n = min(self.collisions, self.log_capacity)
        return list(zip(self.log[0][:n].tolist(), self.log[1][:n].tolist(), self.log[2][:n].tolist()))
