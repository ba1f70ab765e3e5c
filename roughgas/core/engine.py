"""The engine interface: one abstraction, :class:`Engine`, that advances the state of N rough
hard disks or spheres in a periodic box from event to event.

In the spirit of scipy's ``OdeSolver``: a small public driver enforces the invariants and
returns a status, over a narrow private interface that each engine implements.

Public (here, for every engine):

* :meth:`Engine.start` -- equilibration at r = 1, beta = -1 and the quench to T = 1, R = 0 at
  t = 0 (Sec. IV); :meth:`Engine.start_from` -- a given state at t = 0, checked first;
* :meth:`Engine.advance` ``(t_limit, max_collisions)`` -- carries out every event with time
  < ``t_limit`` until ``max_collisions`` pair collisions since the quench; returns a
  :class:`Status`.  It refuses to run before ``start`` and checks that the time and the
  collision count only grow;
* :meth:`Engine.snapshot` -- positions at one common time, velocities and spins as (N, D) and
  (N, 2D - 3) arrays, the box: what observables are computed from;
* :attr:`Engine.state` -- a dataclass that holds every array of the run (a checkpoint is that
  state, see :mod:`roughgas.runner`), :meth:`Engine.restore`;
* :meth:`Engine.counters` -- the event counters, under the names of :data:`COUNTERS`, kept in
  one int64 array of the state; :meth:`Engine.metadata` -- one schema for every engine.

Private (each engine): ``_allocate``, ``_start``, ``_start_from``, ``_advance``, ``_time``,
``_collisions``, ``_arrays_at`` (velocities, spins, positions), ``_collisions_by_particle``.

Units: :mod:`.units`.
"""
from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .collision import coefficient_rows, collision_law
from .initial import check_state
from .scene import Scene

__all__ = ["Engine", "aligned", "EngineError", "Status", "Snapshot", "COUNTERS", "C", "STATE_SCHEMA",
           "StateMismatch", "state_arrays", "state_to_arrays", "state_from_arrays"]

#: the version of the layout of :attr:`Engine.state`; a checkpoint of another is refused
STATE_SCHEMA = 7  # 3: the counter sliding_collisions; 4: the fast engine's packed records (rec, ints, events); 5: its 4-ary event tree; 6: its collision counters in the int32 record, the previous particle in the cell in the event record; 7: the DSMC state's trial and candidate streams and the exact sum of its speed bounds


class Status(enum.IntEnum):
    """What ended a call of :meth:`Engine.advance`."""
    REACHED_TIME = 0        # every event before t_limit is done; the next is at or after it
    REACHED_COLLISIONS = 1  # max_collisions pair collisions since the quench
    NO_EVENTS = 2           # no pair will ever meet again


#: the event counters of every engine, in this order (index constants in :class:`C`)
#: (sliding_collisions: collisions of the cooling run in which a Coulomb-friction contact slid;
#: only the law "coulomb_friction" counts them, every other scene keeps 0)
COUNTERS = ("collisions", "cell_crossings", "repredictions", "partner_rescans", "clamped_to_now",
            "elastic_by_contact_time", "equilibration_collisions", "sliding_collisions")


class C:
    """Indices into the counters array of an engine's state."""
    (COLLISIONS, CELL_CROSSINGS, REPREDICTIONS, PARTNER_RESCANS, CLAMPED, TC, EQUILIBRATION,
     SLIDING) = range(8)


class EngineError(RuntimeError):
    """The engine was used against its interface (advance before start, time going back)."""


@dataclass(frozen=True)
class Snapshot:
    """The state at one time: positions folded into [0, L)^D, velocities (N, D), spins (N, 1) in
    2D and (N, 3) in 3D or None without rotation, the box side L."""
    time: float
    positions: np.ndarray
    velocities: np.ndarray
    spins: np.ndarray | None
    box: float


class Engine:
    """Base of every engine; see the module docstring for the interface."""

    #: the name under which the registry (:mod:`roughgas.engines`) knows the engine
    name: ClassVar[str] = ""

    def __init__(self, scene: Scene, log_capacity: int = 0):
        self.scene = scene
        self.effects = scene.effects()
        self.law = collision_law(scene)
        self.coefficients = coefficient_rows(scene)
        self.D = scene.dimension
        self.N = scene.particles
        self.L = scene.box_length
        self.log_capacity = int(log_capacity)
        self.compile_seconds = 0.0
        self.started = False
        self.state = self._allocate()

    # ---- public driver ------------------------------------------------------------------------
    def start(self) -> None:
        """Steps 1-2 of a run: the equilibrated, quenched state at t = 0, events predicted."""
        self._start()
        self.started = True

    def start_from(self, pos, vel, spin=None) -> None:
        """Start at t = 0 from a given state (no equilibration, no quench), after checking it:
        for hard cases and tests.  pos, vel: (N, D); spin: (N,) in 2D, (N, 3) in 3D."""
        check_state(self.L, pos, vel, spin)
        self._start_from(np.asarray(pos, float), np.asarray(vel, float),
                         None if spin is None else np.asarray(spin, float))
        self.started = True

    def advance(self, t_limit: float, max_collisions: int) -> Status:
        """Carry out every event with time < t_limit until max_collisions pair collisions since
        the quench; the status says which came first (or that no event is left)."""
        if not self.started:
            raise EngineError(f"{self.name} engine: advance() before start()")
        if math.isnan(t_limit):
            raise EngineError("advance(): t_limit is NaN")
        t0, n0 = self.time, self.collisions
        if n0 >= max_collisions:
            return Status.REACHED_COLLISIONS
        status = Status(self._advance(float(t_limit), int(max_collisions)))
        t1, n1 = self.time, self.collisions
        if not (t1 >= t0 and n1 >= n0):
            raise EngineError(f"{self.name} engine broke an invariant: time {t0!r} -> {t1!r}, "
                              f"collisions {n0} -> {n1}")
        return status

    def snapshot(self, t: float | None = None) -> Snapshot:
        """The state at time t (default: the time of the last event); t must not lie before it
        (velocities are constant from the last event to the next)."""
        t = self.time if t is None else float(t)
        vel, spin, pos = self._arrays_at(t)
        return Snapshot(time=t, positions=pos, velocities=vel, spins=spin, box=self.L)

    def restore(self, state) -> None:
        """Continue from a state taken from an engine of the same class and scene."""
        self.state = state
        self.started = True
        self._restored()

    def counters(self) -> dict:
        return dict(zip(COUNTERS, (int(c) for c in self.state.counters)))

    def no_events_reason(self) -> str:
        """Why :meth:`advance` returned NO_EVENTS, in words for the error a runner raises.
        Event-driven engines: no pair will ever meet again; engines with other reasons say so."""
        return "no further event: every pair recedes forever"

    @property
    def time(self) -> float:
        """The time of the last event carried out."""
        return self._time()

    @property
    def collisions(self) -> int:
        """Pair collisions since the quench."""
        return self._collisions()

    def collisions_by_particle(self) -> np.ndarray:
        """Collisions per particle since the start (int64, N): for collapse detection."""
        return self._collisions_by_particle()

    def variant(self) -> dict:
        """What the engine compiled or selected for this scene (run.json's compiled_variant)."""
        return {"dimension": self.D, "rotation": self.effects.rotation,
                "contact_time_model": self.effects.contact_time_model}

    def metadata(self) -> dict:
        """Run metadata, one schema for every engine."""
        return {"engine": self.name, "seed": self.scene.seed, "effects": self.effects.as_dict(),
                "collision_law": self.law.name, "compiled_variant": self.variant(),
                "counters": self.counters(), "final_time": self.time,
                "compile_seconds": self.compile_seconds}

    def state_nbytes(self) -> int:
        """Bytes of every array of the state, the event queue included."""
        return sum(v.nbytes for v in state_arrays(self.state).values())

    #: bytes per particle that a run needs at its peak beyond the state: the initial lattice and
    #: velocities, the arrays of a sample (positions, velocities, spins, the observables'
    #: temporaries).  Measured as (peak resident memory - that of a warm process) / N - state
    #: bytes per particle, runs of N = 10^6 and 2 10^6 with the kurtosis (2026-12-16, fast
    #: engine): 96-112 in 2D, 208 in 3D.  An engine without positions states its own.
    TRANSIENT_BYTES_PER_PARTICLE: ClassVar[dict] = {2: 112, 3: 208}
    #: below this N the state is allocated to be measured; above, it is extrapolated (linear in N)
    _MEASURED_UP_TO: ClassVar[int] = 8192

    @classmethod
    def state_bytes_estimate(cls, scene: Scene) -> int:
        """Bytes of the state (event queue included) a run of the scene allocates, as
        :meth:`state_nbytes` counts them, known before any allocation of that size: the state
        is allocated at N = 4096 and 8192 (same volume fraction) and extended linearly in N;
        the cells grow with the box volume, so with N, at a fixed volume fraction."""
        n = scene.particles
        if n <= cls._MEASURED_UP_TO:
            return cls(scene).state_nbytes()
        n1, n2 = cls._MEASURED_UP_TO // 2, cls._MEASURED_UP_TO
        b1, b2 = (cls(scene.replace(particles=k)).state_nbytes() for k in (n1, n2))
        return int(round(b2 + (b2 - b1) * (n - n2) / (n2 - n1)))

    @classmethod
    def memory_estimate(cls, scene: Scene) -> int:
        """Peak bytes a run of the scene adds to a process: the state and the transients of
        :attr:`TRANSIENT_BYTES_PER_PARTICLE`."""
        return cls.state_bytes_estimate(scene) + scene.particles * cls.TRANSIENT_BYTES_PER_PARTICLE[scene.dimension]

    # ---- private interface (each engine) ------------------------------------------------------
    def _allocate(self):
        raise NotImplementedError

    def _start(self) -> None:
        raise NotImplementedError

    def _start_from(self, pos, vel, spin) -> None:
        raise NotImplementedError

    def _advance(self, t_limit: float, max_collisions: int) -> int:
        raise NotImplementedError

    def _time(self) -> float:
        raise NotImplementedError

    def _collisions(self) -> int:
        raise NotImplementedError

    def _arrays_at(self, t: float):
        raise NotImplementedError

    def _collisions_by_particle(self) -> np.ndarray:
        raise NotImplementedError

    def _restored(self) -> None:
        """After restore(): rebuild whatever is derived from the state (nothing by default)."""


def aligned(n: int, dtype, fill, align: int = 64) -> np.ndarray:
    """A 1-D array of n entries whose data start on an align-byte boundary (a particle record
    then lies in one cache line)."""
    dtype = np.dtype(dtype)
    buf = np.empty(n * dtype.itemsize + align, np.uint8)
    off = (-buf.ctypes.data) % align
    a = buf[off:off + n * dtype.itemsize].view(dtype)
    a[:] = fill
    return a


def state_arrays(state) -> dict:
    """The fields of a state dataclass that are arrays (None fields left out), by name."""
    return {f.name: getattr(state, f.name) for f in dataclasses.fields(state)
            if isinstance(getattr(state, f.name), np.ndarray)}


class StateMismatch(ValueError):
    """A stored state that does not fit the engine and scene it is restored into."""


def state_to_arrays(state) -> dict:
    """Every field of a state dataclass as an array (scalars as 0-d arrays, None left out)."""
    out = {}
    for f in dataclasses.fields(state):
        v = getattr(state, f.name)
        if v is None:
            continue
        out[f.name] = v if isinstance(v, np.ndarray) else np.asarray(v)
    return out


def state_from_arrays(template, arrays: dict):
    """A state of the class of ``template`` (a freshly allocated one for the same scene) from
    stored arrays, each checked for presence, shape and dtype against the template."""
    values = {}
    for f in dataclasses.fields(template):
        ref = getattr(template, f.name)
        have = arrays.get(f.name)
        if ref is None:
            if have is not None:
                raise StateMismatch(f"array '{f.name}' is stored but this scene has none")
            values[f.name] = None
            continue
        if have is None:
            raise StateMismatch(f"array '{f.name}' is missing")
        if isinstance(ref, np.ndarray):
            if have.shape != ref.shape or have.dtype != ref.dtype:
                raise StateMismatch(f"array '{f.name}' has shape {have.shape} and type {have.dtype}; "
                                    f"this scene needs {ref.shape} and {ref.dtype}")
            values[f.name] = np.array(have, copy=True)
        else:
            if have.shape != ():
                raise StateMismatch(f"'{f.name}' must be a scalar, has shape {have.shape}")
            values[f.name] = type(ref)(have[()])
    return type(template)(**values)
