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

from ..core.engine import C, Engine, aligned
from ..core.initial import initial_positions_velocities
from ..core.units import moment_of_inertia
from . import kernels as K

__all__ = ["FastEngine", "FastState", "CELL_OCCUPANCY", "cell_occupancy"]

#: ROUGHGAS_CELL_OCCUPANCY, if set, replaces the measured rule of cell_occupancy (experiments)
_OCCUPANCY_OVERRIDE = os.environ.get("ROUGHGAS_CELL_OCCUPANCY") or None
#: target particles per cell in 3D, at every density (measured: roughgas bench; see README)
CELL_OCCUPANCY = 0.2


def cell_occupancy(dim: int, volume_fraction: float) -> float:
    """Target particles per cell (the cells are at least 1 diameter wide whatever this asks).
    Measured with roughgas bench (chunk medians, 3 interleaved runs each, README): 3D 0.2 at
    volume fractions 0.0021 to 0.25; 2D 0.5 (0.1/phi)^(1/3), 1.08 at phi = 0.01, 0.5 at 0.1,
    0.37 at 0.25 (cells of 1.08 diameters there), and at most 2.5 (measured down to phi =
    0.001, 2.32; not extrapolated further): in 2D a scan covers 9 cells, not 27, so wider cells
    (fewer crossings) pay in dilute gases."""
    if _OCCUPANCY_OVERRIDE:
        return float(_OCCUPANCY_OVERRIDE)
    if dim == 2:
        return min(2.5, 0.5 * (0.1 / volume_fraction) ** (1.0 / 3.0))
    return CELL_OCCUPANCY


def _view(fn, doc):
    """A property that is a view into a packed array of the state (assigning copies into it)."""
    def setter(self, value):
        fn(self)[...] = value
    return property(fn, setter, doc=doc)


#: the event record of a particle: its earliest pair event (time, partner, the partner's ev at
#: prediction, kind), its next cell crossing (time, code 2 d + (v > 0)) and the previous
#: particle in its cell (its collision counter ev is in the int32 record: kernels.EVO)
EVENT_DTYPE = np.dtype([("tpair", np.float64), ("tcross", np.float64), ("ppair", np.int32),
                        ("cpair", np.int32), ("prv", np.int32), ("kpair", np.int8),
                        ("ccross", np.int8), ("pad", np.int16)])


@dataclass
class FastState:
    """Every array of a run, event queue included (what a checkpoint holds).  i32 indices and
    counters fit (N < 2^31).  The per-particle arrays are packed, so that what one step reads
    of a particle lies in one cache line each: the records rec (float64: x, v, clock, next in
    cell), ints (int32: image counters, cell, last partner, collision counter) and events (pair
    event, crossing, previous in cell); the
    names of the former separate arrays (x, v, clock, img, cell, ...) are views into them."""
    rec: np.ndarray      # (N K.R,) float64 records: x (valid at the clock, in [0, L)), v, the
    #                      clock (time of the last collision, the delayed update), next in cell
    spin: np.ndarray     # (1 or 3, N) with rotation, else a size-0 placeholder never read
    last: np.ndarray     # (N,) the t_c model's last collision times, else size 0
    ints: np.ndarray     # (N K.IR,) int32 records: image counters, cell coordinates, the last
    #                      partner (-1 for none), the collisions of the particle
    head: np.ndarray     # (cells,) linked cells: first particle of each cell
    events: np.ndarray   # (N,) EVENT_DTYPE records
    tt: np.ndarray       # (S,) the 4-ary tournament tree (kernels.tree_sizes): times,
    tw: np.ndarray       # (S,) particles
    counters: np.ndarray  # (len(COUNTERS),) int64
    ncoll: np.ndarray    # (1,) pair collisions since the quench
    now: np.ndarray      # (1,) time of the last event
    t_last: np.ndarray   # (1,) time of the last collision

    @property
    def dim(self) -> int:
        """The dimension (1 spin component in 2D, 3 in 3D, also as a placeholder)."""
        return 2 if self.spin.shape[0] == 1 else 3

    def _rows(self):
        return self.rec.reshape(-1, K.R)

    def _irows(self):
        return self.ints.reshape(-1, K.IR)

    x = _view(lambda s: s._rows()[:, K.XO:K.XO + s.dim].T, "(D, N) positions at the clock")
    v = _view(lambda s: s._rows()[:, K.VO:K.VO + s.dim].T, "(D, N) velocities")
    clock = _view(lambda s: s._rows()[:, K.CO], "(N,) time of the last collision")
    nxt_view = property(lambda s: s._rows()[:, K.NX],
                        doc="(N,) next particle in the cell, as the kernels see it (float64)")
    nxt = property(lambda s: s.nxt_view.astype(np.int32),
                   doc="(N,) next particle in the cell, -1 for none (an int32 copy)")
    img = _view(lambda s: s._irows()[:, K.IO:K.IO + s.dim].T, "(D, N) image counters")
    cell = _view(lambda s: s._irows()[:, K.CELLO:K.CELLO + 3].T, "(3, N) cell coordinates")
    partner = _view(lambda s: s._irows()[:, K.PO], "(N,) last partner, -1 for none")
    prv = _view(lambda s: s.events["prv"], "(N,) previous particle in the cell")
    ev = _view(lambda s: s._irows()[:, K.EVO], "(N,) collisions of each particle")
    tpair = _view(lambda s: s.events["tpair"], "(N,) earliest pair event: time")
    ppair = _view(lambda s: s.events["ppair"], "(N,) its partner")
    cpair = _view(lambda s: s.events["cpair"], "(N,) the partner's ev at prediction")
    kpair = _view(lambda s: s.events["kpair"], "(N,) its kind (collision or horizon)")
    tcross = _view(lambda s: s.events["tcross"], "(N,) next cell crossing: time")
    ccross = _view(lambda s: s.events["ccross"], "(N,) its code 2 d + (v > 0)")


class FastEngine(Engine):
    name = "fast"

    def __init__(self, scene, log_capacity: int = 0):
        D, N = scene.dimension, scene.particles
        L = scene.box_length
        # Cells of side >= 1 diameter holding about cell_occupancy() particles: in a dilute gas
        # 1-diameter cells would make every free flight cross ~ (mean free path) cells.  The
        # cell size changes only the scheduling, never an event (contact times are canonical).
        occupancy = cell_occupancy(D, scene.volume_fraction)
        width = max(1.0 + 1e-9, (occupancy / (N / L ** D)) ** (1.0 / D))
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
        ints = aligned(N * K.IR, i32, 0)
        ints[K.PO::K.IR] = -1
        events = aligned(N, EVENT_DTYPE, 0)
        events["prv"] = -1
        events["tpair"] = math.inf
        events["tcross"] = math.inf
        events["ppair"] = -1
        events["ccross"] = -1
        rec = aligned(N * K.R, np.float64, 0.0)
        rec[K.NX::K.R] = -1.0
        S = K.tree_sizes(N)[2]
        return FastState(
            rec=rec, spin=np.zeros((ns, N) if self.effects.rotation else (ns, 0)),
            last=np.full(N if self.effects.contact_time_model else 0, -math.inf),
            ints=ints, head=np.full(self.nside ** D, -1, i32), events=events,
            tt=aligned(S, np.float64, math.inf), tw=aligned(S, i32, 0),
            counters=np.zeros(K.N_COUNTERS, i64),
            ncoll=np.zeros(1, i64), now=np.zeros(1), t_last=np.full(1, -math.inf))

    def _queue(self):
        s = self.state
        return (s.ev, s.tpair, s.ppair, s.cpair, s.kpair, s.tcross, s.ccross, s.tt, s.tw)

    def _predict_all(self):
        s = self.state
        if not self.allpairs:
            K.build_cells(s.x, self.w, self.nside, s.cell, s.head, s.nxt_view, s.prv, s.img)
        s.tcross[:] = math.inf
        self.kern.predict_all(s.now[0], s.rec, s.partner, s.ints, s.cell, s.head,
                              s.nxt_view, self.nside, self.w, self.L, *self._queue())

    def _run_kernel(self, t_limit: float, max_coll: int, coef, tc: float) -> int:
        """Events with time < t_limit until max_coll collisions; returns the kernel's status."""
        s = self.state
        log = self.log if self._log_on else (self.log[0][:0], self.log[1][:0], self.log[2][:0])
        return self.kern.run_events(t_limit, max_coll, s.now, s.rec, s.spin,
                                    s.partner, s.last, s.ints, s.cell, s.head, s.nxt_view, s.prv,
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
        # a restored state (a checkpoint, a copy) need not be aligned: the records and the tree
        # (its groups of 4 children in one cache line) back on 64-byte boundaries (the values
        # are copied as they are)
        for name in ("rec", "ints", "events", "tt", "tw"):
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
