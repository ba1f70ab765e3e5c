"""Long runs users can trust: progress, checkpoints, interrupt and resume.

One abstraction: :class:`Runner` drives a :class:`fast.FastEngine` through the scene's sample
times in chunks of collisions.  Chunking changes nothing in the event sequence (the compiled
loop stops right after a collision and goes on from there), but lets the runner show progress,
write checkpoints and answer Ctrl-C within a fraction of a second.

A checkpoint (``DIR/checkpoint.npz``, written atomically) holds the complete state: every
array of the engine (positions, velocities, spins, clocks, partners, cells, image counters,
collision counters, the event queue), the samples so far, the scene, and the version and source
fingerprint of the compiled kernels.  Resuming from it continues the very same event sequence,
so a resumed run writes the same energies.csv, bit for bit, as an uninterrupted one.
"""
from __future__ import annotations

import io
import json
import math
import os
import signal
import sys
import time as _time
from pathlib import Path

import numpy as np
import pandas as pd

import theory
from fast.engine import STATE_ARRAYS
from .scene import Scene, SceneError, scene_from_dict
from .trajectory import BASE_COLUMNS, Trajectory, versions

__all__ = ["Runner", "CheckpointError", "Interrupted", "load_checkpoint", "CHECKPOINT"]

CHECKPOINT = "checkpoint.npz"
ENGINE_ARRAYS = STATE_ARRAYS  # the whole state of the fast engine, event queue included


class CheckpointError(Exception):
    """A checkpoint that cannot be resumed (corrupt, foreign, or for another scene)."""


class InelasticCollapse(RuntimeError):
    """The event rate diverges: a few particles collide ever faster (Sec. IV).  The message
    names the particles and the rate; the t_c model (contact_time > 0) avoids it."""


class Interrupted(Exception):
    """The run was interrupted (Ctrl-C); a checkpoint was written."""

    def __init__(self, path):
        super().__init__(f"interrupted; checkpoint written to {path}; continue with "
                         f"'roughgas resume {Path(path).parent}'")
        self.path = path


def _version_tag() -> dict:
    import roughgas
    from fast import kernels
    return {"roughgas_version": roughgas.__version__, "kernel_fingerprint": kernels.SOURCE_FINGERPRINT}


class Runner:
    """Runs one scene with the fast engine; see the module docstring.

    Order of operations of :meth:`run`: start (equilibrate, quench) or restore a checkpoint;
    then for each sample time: advance in chunks of collisions (after each chunk: a
    checkpoint if one is due, progress, Ctrl-C); take the sample; check the stop conditions."""

    def __init__(self, scene: Scene, out_dir: Path | None = None, progress: bool = False,
                 checkpoint_every: float | None = None, engine=None):
        import fast
        self.scene = scene
        self.out = Path(out_dir) if out_dir is not None else None
        self.progress = progress
        self.checkpoint_every = checkpoint_every
        self.engine = engine if engine is not None else fast.FastEngine(scene)
        self._interrupt = False
        self._interrupt_after = int(os.environ.get("ROUGHGAS_INTERRUPT_AFTER", "0") or 0)

    # ---- checkpoints --------------------------------------------------------------------------
    def _checkpoint(self, k: int, rows: list, wall: float) -> Path:
        e = self.engine
        arrays = {name: getattr(e, name) for name in ENGINE_ARRAYS}
        meta = {**_version_tag(), "scene": self.scene.to_dict(), "next_sample": k,
                "rows": rows, "wall_seconds": wall, "compile_seconds": e.compile_seconds,
                "equilibration_collisions": e.equilibration_collisions}
        buf = io.BytesIO()
        np.savez(buf, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), **arrays)
        path = self.out / CHECKPOINT
        tmp = path.with_name(f".{CHECKPOINT}.tmp")
        tmp.write_bytes(buf.getvalue())
        os.replace(tmp, path)
        return path

    def _restore(self, ck: dict):
        e = self.engine
        for name in ENGINE_ARRAYS:
            setattr(e, name, ck["arrays"][name].copy())
        e.tau_per_t = theory.tau_from_t(self.scene.dimension, self.scene.volume_fraction, 1.0)
        e.compile_seconds = ck["meta"]["compile_seconds"]
        e.equilibration_collisions = ck["meta"]["equilibration_collisions"]
        # the state must be valid before the first event: positions at a common time
        from reference.initial import check_state
        pos = e.x + e.v * (e.now[0] - e.clock)
        pos -= e.L * np.floor(pos / e.L)
        pos[pos >= e.L] -= e.L
        check_state(e.L, pos.T, e.v.T, e.spin.T if e.spin.size else None)

    # ---- the run ------------------------------------------------------------------------------
    def run(self, resume: dict | None = None) -> Trajectory:
        import fast.kernels as K
        sc, e = self.scene, self.engine
        wall0 = _time.perf_counter()
        e.tau_per_t = theory.tau_from_t(sc.dimension, sc.volume_fraction, 1.0)
        # Ctrl-C from here on sets a flag; the run answers it at the next chunk boundary
        old = signal.signal(signal.SIGINT, self._on_sigint) if self._main_thread() else None
        if resume is None:
            e.start()
            k, rows, wall_before = 0, [], 0.0
        else:
            self._restore(resume)
            k, rows = resume["meta"]["next_sample"], [list(r) for r in resume["meta"]["rows"]]
            wall_before = resume["meta"]["wall_seconds"]
        times = sc.sample_times()
        max_coll = int(math.ceil(sc.stop.collisions_per_particle * e.N / 2.0))
        every = None
        if self.checkpoint_every:
            every = max(1, int(round(self.checkpoint_every * e.N / 2.0)))
        next_ck = (int(e.ncoll[0]) // every + 1) * every if every else None
        chunk, stopped = 4096, "time"
        last_show, run0 = 0.0, _time.perf_counter()
        n0 = int(e.ncoll[0])
        G = theory.time_scale(sc.dimension, sc.volume_fraction)
        ev0, n_chunk0, t_chunk0 = e.ev.copy(), n0, float(e.now[0])
        try:
            while k < len(times):
                target = min(max_coll, int(e.ncoll[0]) + chunk)
                if next_ck is not None:
                    target = min(target, next_ck)
                c0 = _time.perf_counter()
                st = e._advance(times[k], target, e.coef, sc.contact_time)
                dt = _time.perf_counter() - c0
                if st == K.NO_EVENTS:
                    raise RuntimeError("no further event: every pair recedes forever")
                if st == K.REACHED_COLLISIONS:
                    if int(e.ncoll[0]) >= max_coll:
                        stopped = "collisions_per_particle"
                        break
                    chunk = int(min(max(1024, chunk * (0.25 / dt if dt > 0 else 2)), 1 << 22))
                    if int(e.ncoll[0]) - n_chunk0 >= 1024:
                        self._check_collapse(ev0, n_chunk0, t_chunk0, G)
                        ev0, n_chunk0, t_chunk0 = e.ev.copy(), int(e.ncoll[0]), float(e.now[0])
                else:
                    rows.append(e.sample(times[k]))
                    k += 1
                    if rows[-1][2] <= sc.stop.temperature:
                        stopped = "temperature"
                        break
                if next_ck is not None and int(e.ncoll[0]) >= next_ck:
                    self._checkpoint(k, rows, wall_before + _time.perf_counter() - wall0)
                    next_ck += every
                if self._interrupt_after and int(e.ncoll[0]) >= self._interrupt_after:
                    self._interrupt = True
                if self._interrupt:
                    if self.out is None:
                        raise KeyboardInterrupt
                    raise Interrupted(self._checkpoint(k, rows, wall_before + _time.perf_counter() - wall0))
                now = _time.perf_counter()
                if self.progress and now - last_show > 0.5:
                    last_show = now
                    self._show(rows, times[k] if k < len(times) else times[-1], max_coll,
                               (int(e.ncoll[0]) - n0) / max(now - run0, 1e-9))
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
            if self.progress:
                sys.stderr.write("\r\033[K")
                sys.stderr.flush()
        run_seconds = _time.perf_counter() - run0
        counters = dict(zip(__import__("fast").engine.COUNTER_NAMES, (int(c) for c in e.cnt)))
        counters["equilibration_collisions"] = e.equilibration_collisions
        meta = {"engine": "fast", "seed": sc.seed, "effects": sc.effects().as_dict(),
                "compiled_variant": e.variant, "stopped_by": stopped, "counters": counters,
                "final_time": float(e.now[0]), "compile_seconds": e.compile_seconds,
                "run_seconds": run_seconds, "resumed": resume is not None,
                "wall_seconds": wall_before + _time.perf_counter() - wall0,
                **versions(), **_version_tag()}
        columns = list(BASE_COLUMNS) + list(sc.observables)
        return Trajectory(pd.DataFrame(rows, columns=columns), sc, meta)

    def _check_collapse(self, ev0, n0, t0, G):
        """Inelastic collapse: K collisions in less than 1e-6 of the time the Enskog rate at the
        current temperature needs for them (2 K / (N nu_E), nu_E = G T^(1/2) / 2)."""
        e = self.engine
        K = int(e.ncoll[0]) - n0
        dt = float(e.now[0]) - t0
        T, _ = e.temperatures()
        expected = 2.0 * K / (e.N * 0.5 * G * math.sqrt(T)) if T > 0 else math.inf
        if dt < 1e-6 * expected:
            d = e.ev - ev0
            top = np.argsort(d)[::-1][:8]
            top = [int(i) for i in top if d[i] > 0]
            share = float(np.sum(d[top])) / (2 * K)
            rate = K / dt if dt > 0 else math.inf
            raise InelasticCollapse(
                f"inelastic collapse: particles {', '.join(map(str, top))} took part in "
                f"{100 * share:.0f}% of the last {K} collisions, which took {dt:.3g} time units "
                f"at t = {float(e.now[0]):.6g} (event rate {rate:.3g} per unit time, "
                f"{expected / dt if dt > 0 else math.inf:.3g} times the Enskog rate); "
                f"the t_c model (scene field contact_time > 0) avoids it")

    @staticmethod
    def _main_thread() -> bool:
        import threading
        return threading.current_thread() is threading.main_thread()

    def _on_sigint(self, signum, frame):
        self._interrupt = True

    def _show(self, rows, t_next, max_coll, rate):
        e, sc = self.engine, self.scene
        n = int(e.ncoll[0])
        T = rows[-1][2] if rows else 1.0
        t = float(e.now[0])
        eta = (max_coll - n) / rate if rate > 0 else math.inf
        if len(rows) >= 3 and rows[-1][2] < rows[-3][2] and sc.stop.temperature < T:
            # extrapolate ln T in collisions from the last samples
            dlnT = math.log(rows[-3][2] / rows[-1][2])
            dcoll = (rows[-1][4] - rows[-3][4]) * e.N / 2
            if dlnT > 0 and dcoll > 0:
                eta = min(eta, math.log(T / sc.stop.temperature) / dlnT * dcoll / rate)
        eta_s = f"{eta:.0f} s" if math.isfinite(eta) else "?"
        sys.stderr.write(f"\r\033[K{n:,} collisions (c = {2 * n / e.N:.4g}), t = {t:.4g}, "
                         f"tau = {e.tau_per_t * t:.4g}, T = {T:.4g}, {rate:.3g} collisions/s, "
                         f"about {eta_s} left")
        sys.stderr.flush()


def load_checkpoint(out_dir: Path) -> dict:
    """Read and check DIR/checkpoint.npz: version, kernel fingerprint, and the scene against
    DIR/scene.toml.  Raises CheckpointError with the cause."""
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
    missing = [k for k in ENGINE_ARRAYS if k not in arrays]
    if missing or not isinstance(meta, dict) or "scene" not in meta:
        raise CheckpointError(f"checkpoint {path} is not a roughgas checkpoint "
                              f"(missing {', '.join(missing[:3]) or 'metadata'})")
    tag = _version_tag()
    for key in ("roughgas_version", "kernel_fingerprint"):
        if meta.get(key) != tag[key]:
            raise CheckpointError(f"checkpoint {path} was written by another version "
                                  f"({key} {meta.get(key)!r}, this is {tag[key]!r}); "
                                  "rerun the scene with this version")
    try:
        scene = scene_from_dict(meta["scene"])
    except SceneError as ex:
        raise CheckpointError(f"checkpoint {path} holds an invalid scene: {ex}") from None
    scene_file = out / "scene.toml"
    if scene_file.exists():
        from .scene import load_scene
        if load_scene(scene_file) != scene:
            raise CheckpointError(f"the scene in {scene_file} differs from the checkpoint's; "
                                  "a checkpoint continues only the scene it was written for")
    return {"meta": meta, "arrays": arrays, "scene": scene}
