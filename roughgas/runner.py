"""Long runs users can trust: samples, stop conditions, progress, checkpoints, interrupt and
resume, collapse detection and metadata, for every engine.

One abstraction: :class:`Runner` drives any engine of the registry (:mod:`roughgas.engines`)
through the scene's sample times, in chunks of collisions, using only the engine interface of
:mod:`roughgas.core.engine`.  Chunking changes nothing in the event sequence (an engine stops
right after a collision and goes on from there), but lets the runner show progress, write
checkpoints and answer Ctrl-C within a fraction of a second.

A checkpoint (``DIR/checkpoint.npz``, written atomically) is the engine's whole state (every
array of :attr:`Engine.state`, the event queue included) with a schema version, the samples so
far, the scene, the engine's name, and the fingerprint of the code that computed it.  Resuming
from it continues the very same event sequence, so a resumed run writes the same energies.csv,
bit for bit, as an uninterrupted one.

Distributions (``distributions=True``, ``roughgas run --distributions``): the histograms of
:func:`roughgas.core.observables.distribution` of the speed and the spin magnitude at the first
sample, at the first sample of each decade of tau (tau in [10^j, 10^(j+1))) and at the last
sample of the run, whichever stop ended it; the spin histogram where it is defined (not at R = 0,
right after the quench).  Written as ``DIR/distributions.csv`` by the trajectory.  The histograms
taken so far (and those of the latest sample, the last one if the run ends there) are in the
checkpoint's metadata, so a resumed run writes the same file as an uninterrupted one.  Nothing
of it is computed without the flag.
"""
from __future__ import annotations

import functools
import io
import json
import math
import os
import signal
import sys
import threading
import time as _time
from pathlib import Path

import numpy as np
import pandas as pd

from . import theory
from ._version import __version__
from .core import sources
from .core.engine import STATE_SCHEMA, Engine, StateMismatch, Status, state_from_arrays, state_to_arrays
from .core.initial import check_state
from .core.observables import DISTRIBUTION_QUANTITIES, OBSERVABLES, distribution, temperatures
from .core.scene import Scene, SceneError, load_scene, scene_from_dict
from .core.trajectory import BASE_COLUMNS, Trajectory, distributions_frame, versions
from .engines import engine_class
from .snapshots import picture, selected_samples, snapshot_path

__all__ = ["run", "Runner", "CheckpointError", "Interrupted", "InelasticCollapse", "OutputError",
           "load_checkpoint", "code_fingerprint", "CHECKPOINT"]

CHECKPOINT = "checkpoint.npz"


class CheckpointError(Exception):
    """A checkpoint that cannot be resumed (corrupt, foreign, or for another scene)."""


class InelasticCollapse(RuntimeError):
    """The event rate diverges: a few particles collide ever faster (Sec. IV).  The message
    names the particles and the rate; the t_c model (contact_time > 0) avoids it.  The samples
    taken before it are in :attr:`trajectory`."""

    def __init__(self, message, trajectory=None):
        super().__init__(message)
        self.trajectory = trajectory


class OutputError(OSError):
    """The output folder cannot be written any more; the message says where the last
    checkpoint is."""


class Interrupted(Exception):
    """The run was interrupted (Ctrl-C); a checkpoint was written."""

    def __init__(self, path):
        super().__init__(f"interrupted; checkpoint written to {path}; continue with "
                         f"'roughgas resume {Path(path).parent}'")
        self.path = path


@functools.lru_cache(maxsize=None)
def code_fingerprint(engine: str | type) -> str:
    """A hash of the sources of an engine and of everything it imports: a run or checkpoint of
    another fingerprint may hold other events."""
    cls = engine_class(engine) if isinstance(engine, str) else engine
    return sources.fingerprint([cls.__module__])


def sample_row(engine: Engine, scene: Scene, t: float, tau_per_t: float) -> list:
    """One row of energies.csv at time t: t, tau, T, R, collisions per particle, then the
    observables the scene asks for, in its order."""
    return _sample(engine, scene, t, tau_per_t)[0]


def _sample(engine: Engine, scene: Scene, t: float, tau_per_t: float):
    """The row of :func:`sample_row` and the snapshot it was computed from."""
    snap = engine.snapshot(t)
    T, R = temperatures(snap, scene)
    row = [t, tau_per_t * t, T, R, 2.0 * engine.collisions / engine.N]
    row.extend(OBSERVABLES[name].function(snap, scene) for name in scene.observables)
    return row, snap


def _decade(tau: float) -> float:
    """The decade j of tau in [10^j, 10^(j+1)); -inf for tau <= 0."""
    return math.floor(math.log10(tau)) if tau > 0 else -math.inf


def distribution_entries(snap, scene: Scene, k: int) -> list[dict]:
    """The histograms of sample k: the speed, and the spin magnitude where it is defined."""
    out = []
    for q in DISTRIBUTION_QUANTITIES:
        counts = distribution(snap, scene, q)
        if counts is not None:
            out.append({"sample": k, "quantity": q, "counts": [int(c) for c in counts]})
    return out


class Runner:
    """Runs one scene with one engine; see the module docstring.

    Order of operations of :meth:`run`: start (equilibrate, quench) or restore a checkpoint;
    then for each sample time: advance in chunks of collisions (after each chunk: collapse
    check, a checkpoint if one is due, Ctrl-C, progress); take the sample; check the stop
    conditions; last, the trajectory with the run's metadata."""

    def __init__(self, scene: Scene, out_dir: Path | None = None, progress: bool = False,
                 checkpoint_every: float | None = None, engine: str | Engine = "fast",
                 distributions: bool = False, snapshots=None):
        self.scene = scene
        self.distributions = bool(distributions)
        # pictures of the particles (roughgas.snapshots): None, True (first, per decade, last)
        # or a list of tau values (the first sample at or after each)
        if snapshots is not None and snapshots is not False and out_dir is None:
            raise ValueError("snapshots are pictures written under the output folder: give out_dir")
        self.snapshots = None if snapshots is None or snapshots is False else (
            True if snapshots is True else [float(a) for a in snapshots])
        self._pictures: list[str] = []
        self._last_snap = None
        # the histograms kept (first sample, one per decade of tau) and those of the latest
        # sample when it is not one of them (the last sample, if the run ends there)
        self._dist_taken: list[dict] = []
        self._dist_latest: list[dict] = []
        self.out = Path(out_dir) if out_dir is not None else None
        self.progress = progress
        self.checkpoint_every = checkpoint_every
        cls = engine_class(engine) if isinstance(engine, str) else type(engine)
        spatial = [o for o in scene.observables if OBSERVABLES[o].needs_positions]
        if spatial and not getattr(cls, "has_positions", True):
            raise SceneError(f"observables {', '.join(spatial)}: they need the particles' positions, "
                             f"which the {cls.name} engine does not have (use the fast or reference "
                             f"engine, or leave them out)")
        if self.snapshots is not None and not getattr(cls, "has_positions", True):
            raise SceneError(f"snapshots: pictures of the particles need their positions, which the "
                             f"{cls.name} engine does not have (use the fast or reference engine)")
        if isinstance(engine, str):
            from .memory import check
            check(scene, cls)      # before the state is allocated: one line, exit code 2
        self.engine = cls(scene) if isinstance(engine, str) else engine
        self._interrupt = False
        self._in_loop = False
        self._resend = None      # the timer that sends a Ctrl-C again (see _on_sigint)
        self._interrupt_after = int(os.environ.get("ROUGHGAS_INTERRUPT_AFTER", "0") or 0)
        self._last_checkpoint: Path | None = None

    # ---- checkpoints --------------------------------------------------------------------------
    def _checkpoint(self, k: int, rows: list, wall: float) -> Path:
        e = self.engine
        meta = {"schema": STATE_SCHEMA, "engine": e.name, "roughgas_version": __version__,
                "code_fingerprint": code_fingerprint(type(e)), "scene": self.scene.to_dict(),
                "next_sample": k, "rows": rows, "wall_seconds": wall,
                "compile_seconds": e.compile_seconds}
        if self.distributions:
            meta["distributions"] = {"taken": self._dist_taken, "latest": self._dist_latest}
        if self.snapshots is not None:
            meta["snapshots"] = {"at": self.snapshots, "drawn": self._pictures}
        buf = io.BytesIO()
        np.savez(buf, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
                 **state_to_arrays(e.state))
        path = self.out / CHECKPOINT
        tmp = path.with_name(f".{CHECKPOINT}.tmp")
        try:
            tmp.write_bytes(buf.getvalue())
            os.replace(tmp, path)
        except OSError as ex:
            where = (f"the last checkpoint is {self._last_checkpoint} (continue with 'roughgas "
                     f"resume {self.out}')" if self._last_checkpoint else "no checkpoint was written")
            raise OutputError(f"cannot write the checkpoint {path}: {ex.strerror or ex}; {where}") from None
        self._last_checkpoint = path
        return path

    def _restore(self, ck: dict):
        e = self.engine
        if ck["meta"].get("engine") != e.name:
            raise CheckpointError(f"the checkpoint is of the {ck['meta'].get('engine')} engine, "
                                  f"not of the {e.name} engine")
        try:
            e.restore(state_from_arrays(e.state, ck["arrays"]))
        except StateMismatch as ex:
            raise CheckpointError(f"checkpoint does not fit its scene: {ex}") from None
        e.compile_seconds = ck["meta"]["compile_seconds"]
        # the state must be valid before the first event: positions at a common time
        snap = e.snapshot()
        check_state(e.L, snap.positions, snap.velocities, snap.spins)

    # ---- the run ------------------------------------------------------------------------------
    def run(self, resume: dict | None = None) -> Trajectory:
        sc, e = self.scene, self.engine
        wall0 = _time.perf_counter()
        tau_per_t = theory.tau_from_t(sc.dimension, sc.volume_fraction, 1.0)
        if resume is not None:
            self._restore_distributions(resume["meta"])
            snaps = resume["meta"].get("snapshots")
            if snaps is not None and self.out is not None:   # a resumed run keeps drawing them
                self.snapshots = snaps["at"]
                self._pictures = list(snaps["drawn"])
        # Ctrl-C: while starting (compiling, equilibrating) it interrupts at once; in the event
        # loop it sets a flag that is answered at the next chunk boundary
        old = signal.signal(signal.SIGINT, self._on_sigint) if _main_thread() else None
        try:
            if resume is None:
                e.start()
                k, rows, wall_before = 0, [], 0.0
            else:
                self._restore(resume)
                k, rows = resume["meta"]["next_sample"], [list(r) for r in resume["meta"]["rows"]]
                wall_before = resume["meta"]["wall_seconds"]
                if self.out is not None and (self.out / CHECKPOINT).exists():
                    self._last_checkpoint = self.out / CHECKPOINT
        except BaseException:
            # interrupted (or failed) while starting: the caller's handler again, and no Ctrl-C
            # sent again later by a pending timer (it would kill the process by SIGINT while
            # the caller reports the interruption)
            self._cancel_resend()
            if old is not None:
                signal.signal(signal.SIGINT, old)
            raise
        times = sc.sample_times()
        max_coll = int(math.ceil(sc.stop.collisions_per_particle * e.N / 2.0))
        every = None
        if self.checkpoint_every:
            every = max(1, int(round(self.checkpoint_every * e.N / 2.0)))
        next_ck = (e.collisions // every + 1) * every if every else None
        chunk, stopped = 4096, "time"
        last_show, run0 = 0.0, _time.perf_counter()
        n0 = e.collisions
        G = theory.time_scale(sc.dimension, sc.volume_fraction)
        ev0, n_chunk0, t_chunk0 = e.collisions_by_particle(), n0, e.time
        self._in_loop = True
        try:
            while k < len(times):
                target = min(max_coll, e.collisions + chunk)
                if next_ck is not None:
                    target = min(target, next_ck)
                c0 = _time.perf_counter()
                st = e.advance(times[k], target)
                dt = _time.perf_counter() - c0
                if st == Status.NO_EVENTS:
                    raise RuntimeError(e.no_events_reason())
                if st == Status.REACHED_COLLISIONS:
                    if e.collisions >= max_coll:
                        stopped = "collisions_per_particle"
                        break
                    chunk = int(min(max(1024, chunk * (0.25 / dt if dt > 0 else 2)), 1 << 22))
                    if e.collisions - n_chunk0 >= 1024:
                        message = self._collapse(ev0, n_chunk0, t_chunk0, G)
                        if message:
                            meta = self._metadata("inelastic_collapse", resume, wall_before, wall0, run0)
                            meta["collapse"] = message
                            raise InelasticCollapse(message, self._trajectory(rows, meta))
                        ev0, n_chunk0, t_chunk0 = e.collisions_by_particle(), e.collisions, e.time
                else:
                    row, snap = _sample(e, sc, times[k], tau_per_t)
                    rows.append(row)
                    if self.distributions:
                        self._take_distributions(snap, rows)
                    if self.snapshots is not None:
                        self._take_picture(snap, rows)
                    k += 1
                    if rows[-1][2] <= sc.stop.temperature:
                        stopped = "temperature"
                        break
                if next_ck is not None and e.collisions >= next_ck:
                    self._checkpoint(k, rows, wall_before + _time.perf_counter() - wall0)
                    next_ck += every
                if self._interrupt_after and e.collisions >= self._interrupt_after:
                    self._interrupt = True
                if self._interrupt:
                    if self.out is None:
                        raise KeyboardInterrupt
                    raise Interrupted(self._checkpoint(k, rows, wall_before + _time.perf_counter() - wall0))
                now = _time.perf_counter()
                if self.progress and now - last_show > 0.5:
                    last_show = now
                    self._show(rows, max_coll, (e.collisions - n0) / max(now - run0, 1e-9), tau_per_t)
        finally:
            self._in_loop = False
            self._cancel_resend()
            if old is not None:
                signal.signal(signal.SIGINT, old)
            if self.progress:
                sys.stderr.write("\r\033[K")
                sys.stderr.flush()
        if self.snapshots is True and self._last_snap is not None and rows:
            k_last, snap_last = self._last_snap
            if k_last == len(rows) - 1 and not snapshot_path(self.out, k_last).exists():
                self._draw(snap_last, k_last, rows[k_last][1])
        return self._trajectory(rows, self._metadata(stopped, resume, wall_before, wall0, run0))

    # ---- pictures -----------------------------------------------------------------------------
    def _take_picture(self, snap, rows):
        """Draw sample k = len(rows) - 1 if it is selected (roughgas.snapshots.selected_samples)."""
        k = len(rows) - 1
        taus = [r[1] for r in rows]
        at = None if self.snapshots is True else self.snapshots
        if k in selected_samples(taus, at):
            self._draw(snap, k, taus[k])
        self._last_snap = (k, snap)

    def _draw(self, snap, k, tau):
        path = picture(snap, self.scene, snapshot_path(self.out, k), tau)
        self._pictures.append(str(path.relative_to(self.out)))

    def _metadata(self, stopped, resume, wall_before, wall0, run0) -> dict:
        e = self.engine
        resumed_collisions = e.collisions - (resume["arrays_collisions"] if resume else 0)
        return {**e.metadata(), "stopped_by": stopped, "run_seconds": _time.perf_counter() - run0,
                "resumed": resume is not None, "collisions_this_part": resumed_collisions,
                "wall_seconds": wall_before + _time.perf_counter() - wall0,
                "code_fingerprint": code_fingerprint(type(e)), **versions(),
                **({"snapshots": list(self._pictures)} if self.snapshots is not None else {})}

    def _trajectory(self, rows, meta) -> Trajectory:
        columns = list(BASE_COLUMNS) + list(self.scene.observables)
        samples = pd.DataFrame(rows, columns=columns)
        dist = None
        if self.distributions:
            dist = distributions_frame(self._dist_taken + self._dist_latest, samples, self.engine.N)
        return Trajectory(samples, self.scene, meta, distributions=dist)

    # ---- distributions ------------------------------------------------------------------------
    def _take_distributions(self, snap, rows):
        """After sample k = len(rows) - 1: keep its histograms if it is the first sample or the
        first of its decade of tau, else hold them as the latest (the last, if the run ends)."""
        k = len(rows) - 1
        entries = distribution_entries(snap, self.scene, k)
        if k == 0 or _decade(rows[k][1]) > _decade(rows[k - 1][1]):
            self._dist_taken.extend(entries)
            self._dist_latest = []
        else:
            self._dist_latest = entries

    def _restore_distributions(self, meta: dict):
        d = meta.get("distributions")
        if d is None:
            if self.distributions:
                raise CheckpointError("the checkpoint was written by a run without distributions; "
                                      "they cannot be added to a resumed run (rerun the scene)")
            return
        self.distributions = True  # a resumed run keeps them
        self._dist_taken = [dict(x) for x in d["taken"]]
        self._dist_latest = [dict(x) for x in d["latest"]]

    def _collapse(self, ev0, n0, t0, G) -> str | None:
        """Inelastic collapse: K collisions in less than 1e-6 of the time the Enskog rate at the
        current temperature needs for them (2 K / (N nu_E), nu_E = G T^(1/2) / 2).  Returns the
        message naming the particles, or None."""
        e = self.engine
        K = e.collisions - n0
        dt = e.time - t0
        T, _ = temperatures(e.snapshot(), self.scene)
        expected = 2.0 * K / (e.N * 0.5 * G * math.sqrt(T)) if T > 0 else math.inf
        if not dt < 1e-6 * expected:
            return None
        d = e.collisions_by_particle() - ev0
        top = np.argsort(d)[::-1][:8]
        top = [int(i) for i in top if d[i] > 0]
        share = float(np.sum(d[top])) / (2 * K)
        rate = K / dt if dt > 0 else math.inf
        return (f"inelastic collapse: particles {', '.join(map(str, top))} took part in "
                f"{100 * share:.0f}% of the last {K} collisions, which took {dt:.3g} time units "
                f"at t = {e.time:.6g} (event rate {rate:.3g} per unit time, "
                f"{expected / dt if dt > 0 else math.inf:.3g} times the Enskog rate); "
                f"the t_c model (scene field contact_time > 0) avoids it")

    def _on_sigint(self, signum, frame):
        self._interrupt = True
        if self._in_loop:
            return  # answered at the next chunk boundary, with a checkpoint
        # while starting (compiling, equilibrating): at once.  Where an exception would be
        # swallowed and printed as "Exception ignored" -- inside a ctypes callback of the
        # compiler (llvmlite), or a __del__ (llvmlite's, freeing compiled code, which calls
        # back into numba) -- the signal is sent again a moment later instead.
        if _would_be_swallowed(frame):
            self._cancel_resend()           # at most one pending
            self._resend = threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGINT))
            self._resend.daemon = True
            self._resend.start()
            return
        self._cancel_resend()
        raise KeyboardInterrupt

    def _cancel_resend(self):
        """Cancel the Ctrl-C that :meth:`_on_sigint` would send again (if not sent yet)."""
        if self._resend is not None:
            self._resend.cancel()
            self._resend = None

    def _show(self, rows, max_coll, rate, tau_per_t):
        e, sc = self.engine, self.scene
        n = e.collisions
        T = rows[-1][2] if rows else 1.0
        t = e.time
        eta = (max_coll - n) / rate if rate > 0 else math.inf
        if len(rows) >= 3 and rows[-1][2] < rows[-3][2] and sc.stop.temperature < T:
            # extrapolate ln T in collisions from the last samples
            dlnT = math.log(rows[-3][2] / rows[-1][2])
            dcoll = (rows[-1][4] - rows[-3][4]) * e.N / 2
            if dlnT > 0 and dcoll > 0:
                eta = min(eta, math.log(T / sc.stop.temperature) / dlnT * dcoll / rate)
        # no estimate where T does not fall and the collision stop is out of reach
        eta_s = f"{eta:.0f} s" if math.isfinite(eta) and eta < 1e6 else "?"
        sys.stderr.write(f"\r\033[K{n:,} collisions (c = {2 * n / e.N:.4g}), t = {t:.4g}, "
                         f"tau = {tau_per_t * t:.4g}, T = {T:.4g}, {rate:.3g} collisions/s, "
                         f"about {eta_s} left")
        sys.stderr.flush()


def run(scene: Scene, engine: str | Engine = "fast", out_dir: str | Path | None = None,
        progress: bool = False, checkpoint_every: float | None = None,
        distributions: bool = False, snapshots=None) -> Trajectory:
    """Run one scene to its stop conditions and return the :class:`Trajectory`.

    ``engine``: a registry name (``"fast"``, ``"reference"``) or an engine instance.  With
    ``out_dir``, checkpoints (every ``checkpoint_every`` collisions per particle) and Ctrl-C
    write ``out_dir/checkpoint.npz``; the trajectory itself is written by ``Trajectory.write``.
    ``distributions``: also the speed and spin distributions at a few samples
    (``Trajectory.distributions``, written as distributions.csv; see the module docstring).
    ``snapshots``: True (the first sample, the first of each decade of tau, the last) or a list
    of tau values: PNG pictures of the particles under ``out_dir/snapshots``
    (:mod:`roughgas.snapshots`)."""
    return Runner(scene, out_dir, progress=progress, checkpoint_every=checkpoint_every,
                  engine=engine, distributions=distributions, snapshots=snapshots).run()


def _would_be_swallowed(frame) -> bool:
    """Whether an exception raised from a signal handler at ``frame`` would be swallowed (and
    printed as "Exception ignored in ..."): some frame of the stack is llvmlite's (its ctypes
    callbacks) or a ``__del__`` (a Ctrl-C on 2026-12-22 arrived in numba code called from
    llvmlite's ObjectRef.__del__, three frames below it)."""
    f = frame
    while f is not None:
        if "llvmlite" in f.f_code.co_filename or f.f_code.co_name == "__del__":
            return True
        f = f.f_back
    return False


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def load_checkpoint(out_dir: Path) -> dict:
    """Read and check DIR/checkpoint.npz: schema, version, code fingerprint, and the scene
    against DIR/scene.toml.  Raises CheckpointError with the cause."""
    out = Path(out_dir)
    path = out / CHECKPOINT
    if not path.exists():
        raise CheckpointError(f"no checkpoint in {out} (expected {path})")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(bytes(z["meta"]).decode())
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except Exception as ex:  # noqa: BLE001 -- any failure to read means corrupt
        raise CheckpointError(f"checkpoint {path} is corrupt or not a roughgas checkpoint "
                              f"({type(ex).__name__})") from None
    if not isinstance(meta, dict) or "scene" not in meta or "engine" not in meta:
        raise CheckpointError(f"checkpoint {path} is not a roughgas checkpoint (no metadata)")
    if meta.get("schema") != STATE_SCHEMA:
        raise CheckpointError(f"checkpoint {path} has state schema {meta.get('schema')!r}, this "
                              f"version reads {STATE_SCHEMA}; rerun the scene with this version")
    try:
        fp = code_fingerprint(meta["engine"])
    except ValueError as ex:
        raise CheckpointError(f"checkpoint {path}: {ex}") from None
    for key, now in (("roughgas_version", __version__), ("code_fingerprint", fp)):
        if meta.get(key) != now:
            raise CheckpointError(f"checkpoint {path} was written by another version "
                                  f"({key} {meta.get(key)!r}, this is {now!r}); "
                                  "rerun the scene with this version")
    try:
        scene = scene_from_dict(meta["scene"])
    except SceneError as ex:
        raise CheckpointError(f"checkpoint {path} holds an invalid scene: {ex}") from None
    scene_file = out / "scene.toml"
    if scene_file.exists() and load_scene(scene_file) != scene:
        raise CheckpointError(f"the scene in {scene_file} differs from the checkpoint's; "
                              "a checkpoint continues only the scene it was written for")
    n = arrays.get("ncoll", arrays.get("collisions"))
    return {"meta": meta, "arrays": arrays, "scene": scene, "engine": meta["engine"],
            "arrays_collisions": int(np.asarray(n).ravel()[0]) if n is not None else 0}
