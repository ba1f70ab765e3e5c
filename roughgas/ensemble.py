"""Ensembles of seeds and sweeps over scene fields.

One abstraction: a *task* is one (scene, output folder) run; :func:`run_tasks` hands tasks to
any ``concurrent.futures.Executor`` (default: a local process pool; with one process, or one
task to run, the tasks run in this process), or to a ``dask.distributed`` client, whose
workers need no shared file system (:mod:`roughgas.cluster`).  Every task is deterministic in its scene, so results do not
depend on the number or order of processes.

Reuse, and only of what matches: a task whose folder already holds a finished run
(energies.csv and run.json) is skipped, and one that holds a checkpoint is resumed, only when
the stored scene, engine and code fingerprint (:func:`roughgas.runner.code_fingerprint`) equal
the requested ones exactly.  Otherwise the task is refused (:class:`StaleResult`, one line that
names the differing fields), before anything runs, or with ``force=True`` its stale outputs are
deleted and it is rerun.

Ctrl-C stops the whole job (:class:`TasksInterrupted`): no pending task starts, the running ones
write their checkpoints, and rerunning the same tasks finishes them.
"""
from __future__ import annotations

import ast
import contextlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time as _time
import tomllib
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np
import pandas as pd

from .core.scene import Scene, SceneError, load_scene, read_text_file, scene_from_dict
from .core.trajectory import from_strict_json, write_atomic
from .engines import ENGINES
from .errors import UsageError
from .runner import (CHECKPOINT, CheckpointError, InelasticCollapse, Interrupted, Runner,
                     code_fingerprint, load_checkpoint)

__all__ = ["parse_seeds", "run_task", "run_tasks", "shared_pool", "remote_inputs", "ensemble_table", "run_ensemble",
           "load_sweep", "run_sweep", "task_status", "StaleResult", "TasksInterrupted",
           "TasksCollapsed", "MAX_SEEDS"]

ENSEMBLE_COLUMNS = ["t", "tau", "T_mean", "T_sem", "R_mean", "R_sem",
                    "collisions_per_particle_mean", "seeds"]

#: the most seeds one ensemble or sweep may name (a typo like 1-100000000 is refused)
MAX_SEEDS = 10_000

#: the files a run writes into its folder; --force deletes these (and only these) of a stale run
RUN_FILES = ("energies.csv", "run.json", CHECKPOINT, "scene.toml", "distributions.csv")


class StaleResult(UsageError):
    """A folder holds a run or checkpoint of another scene, engine or code version."""


class TasksInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a job of tasks: pending tasks were not started, running ones wrote their
    checkpoints.  ``finished``, ``checkpointed``: the folders; ``total``: the number of tasks."""

    def __init__(self, finished=(), checkpointed=(), total=0):
        super().__init__(f"interrupted: {len(finished)} of {total} runs finished, "
                         f"{len(checkpointed)} checkpointed")
        self.finished, self.checkpointed, self.total = list(finished), list(checkpointed), total


class TasksCollapsed(InelasticCollapse):
    """Some tasks ended in an inelastic collapse (their samples are in their folders); the
    other tasks ran to their ends.  ``folders``: the collapsed ones."""

    def __init__(self, message, folders=()):
        super().__init__(message)
        self.folders = list(folders)


def parse_seeds(spec, what: str = "--seeds") -> list[int]:
    """'1-16' or '1,3,5-8' -> a sorted list of distinct seeds (at most MAX_SEEDS of them)."""
    seeds: set[int] = set()
    text = str(spec).strip()
    usage = f"{what} takes a list like 1-16 or 1,3,5-8"
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                lo, hi = (int(x) for x in part.split("-", 1))
            else:
                lo = hi = int(part)
        except ValueError:
            raise SceneError(f"{usage}, got {text!r}") from None
        if hi < lo:
            raise SceneError(f"{what} {text}: the range {part} goes down; write {hi}-{lo}")
        if hi - lo + 1 > MAX_SEEDS or len(seeds) + (hi - lo + 1) > 2 * MAX_SEEDS:
            raise SceneError(f"{what} {text}: {hi - lo + 1} seeds; at most {MAX_SEEDS} are "
                             "allowed in one ensemble")
        seeds.update(range(lo, hi + 1))
        if len(seeds) > MAX_SEEDS:
            raise SceneError(f"{what} {text}: more than {MAX_SEEDS} seeds; at most {MAX_SEEDS} "
                             "are allowed in one ensemble")
    if not seeds or min(seeds) < 0:
        raise SceneError(f"{what} must name seeds >= 0, got {text!r}")
    if max(seeds) > 2 ** 63 - 1:
        raise SceneError(f"{what} must name seeds below 2^63, got {text!r}")
    return sorted(seeds)


# ---- one task -------------------------------------------------------------------------------
def _fmt(v) -> str:
    if v is None:
        return "none"
    if isinstance(v, str) and len(v) > 16:
        return v[:12] + "..."
    return f"{v:g}" if isinstance(v, float) else str(v)


def _differences_line(diffs) -> str:
    """[(field, stored, asked)] -> 'restitution (0.99 stored, 0.5 asked), engine (...)'."""
    return ", ".join(f"{k} ({_fmt(a)} stored, {_fmt(b)} asked)" for k, a, b in diffs)


def _compare(stored_scene: dict, stored_engine, stored_fp, sc: Scene, engine: str) -> list:
    try:
        old = scene_from_dict(stored_scene)
        diffs = old.differences(sc)
    except (SceneError, TypeError):
        diffs = [("scene", "an invalid scene", "this scene")]
    if stored_engine != engine:
        diffs.append(("engine", stored_engine, engine))
    now = code_fingerprint(engine)
    if stored_fp != now:
        diffs.append(("code_fingerprint", stored_fp, now))
    return diffs


def task_status(scene: Scene, out_dir, engine: str = "fast") -> tuple[str, str | None]:
    """What a task's folder holds: ("done", None) a finished run of exactly this task,
    ("resume", None) its checkpoint, ("new", None) neither, or ("stale", why) a run or a
    checkpoint of another scene, engine or code version (why: the differing fields)."""
    out = Path(out_dir)
    if (out / "energies.csv").exists():
        try:
            meta = json.loads((out / "run.json").read_text())
            stored = (from_strict_json(meta["scene"]), meta.get("engine"), meta.get("code_fingerprint"))
        except FileNotFoundError:
            return "stale", "has energies.csv but no run.json to say what it is"
        except (OSError, ValueError, KeyError, TypeError):
            return "stale", "has a run.json that cannot be read"
        diffs = _compare(*stored, scene, engine)
        return ("stale", "stored run differs in " + _differences_line(diffs)) if diffs else ("done", None)
    if (out / CHECKPOINT).exists():
        try:
            ck = load_checkpoint(out)
        except CheckpointError as e:
            return "stale", str(e)
        diffs = _compare(ck["meta"]["scene"], ck["engine"], ck["meta"].get("code_fingerprint"),
                         scene, engine)
        return ("stale", "stored checkpoint differs in " + _differences_line(diffs)) if diffs \
            else ("resume", None)
    return "new", None


def _clear(out: Path):
    for name in RUN_FILES:
        (out / name).unlink(missing_ok=True)


def run_task(scene_dict: dict, out_dir: str, engine: str = "fast",
             checkpoint_every: float | None = None, force: bool = False) -> str:
    """Run one scene into out_dir: skip it if the folder holds this very run, resume it from
    this very run's checkpoint; a run or checkpoint of another scene, engine or code version
    raises :class:`StaleResult`, or with ``force`` is deleted and rerun.  Returns out_dir."""
    out = Path(out_dir)
    sc = scene_from_dict(scene_dict)
    status, why = task_status(sc, out, engine)
    if status == "done":
        return out_dir
    if status == "stale":
        if not force:
            raise StaleResult(f"{out}: {why}; use --force to rerun")
        _clear(out)
    out.mkdir(parents=True, exist_ok=True)
    resume = load_checkpoint(out) if status == "resume" else None
    if resume is None:
        write_atomic(out / "scene.toml", sc.to_toml())
    try:
        traj = Runner(sc, out, checkpoint_every=checkpoint_every, engine=engine).run(resume)
    except InelasticCollapse as e:
        e.trajectory.write(out)
        raise
    traj.write(out)
    (out / CHECKPOINT).unlink(missing_ok=True)
    return out_dir


# ---- many tasks -----------------------------------------------------------------------------
def default_executor(jobs: int | None = None) -> Executor:
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    return ProcessPoolExecutor(max_workers=_jobs(jobs), mp_context=ctx)


def _jobs(jobs) -> int:
    if jobs is None:
        return os.cpu_count() or 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise UsageError(f"jobs must be a whole number >= 1, got {jobs!r}")
    return jobs


# worker side of the own process pool: SIGINT only marks the worker (no traceback while it
# waits for work); the Runner answers it while a task runs; a marked worker starts no task
_STOP = None
_SIGINT_SEEN = False


def _worker_init(stop_event):
    global _STOP
    _STOP = stop_event
    signal.signal(signal.SIGINT, _worker_sigint)


def _worker_sigint(signum, frame):
    global _SIGINT_SEEN
    _SIGINT_SEEN = True


def _pool_task(task, force):
    if _SIGINT_SEEN or (_STOP is not None and _STOP.is_set()):
        return None  # cancelled: the job was interrupted before this task started
    try:
        return run_task(*task, force=force)
    except (KeyboardInterrupt, Interrupted):
        return None


class _SharedPool:
    """The process pool of :func:`shared_pool`: started at the first job of tasks that needs
    one, then reused; thrown away after a job that was interrupted or failed (its workers were
    told to stop)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.ex = None
        self.stop = None

    def get(self):
        if self.ex is None:
            self.ex, self.stop = _own_pool(self.workers)
        return self.ex, self.stop

    def discard(self):
        if self.ex is not None:
            ex, self.ex, self.stop = self.ex, None, None
            ex.shutdown(wait=True, cancel_futures=True)


_SHARED: _SharedPool | None = None


def _own_pool(workers: int):
    """A pool of spawned workers that answer Ctrl-C as :func:`run_tasks` expects, and the event
    that tells them to start no further task."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(stop,)), stop


@contextlib.contextmanager
def shared_pool(jobs: int | None = None):
    """Within the block, every :func:`run_tasks` that would start its own pool of ``jobs``
    processes uses one pool instead, started once and stopped at the end of the block (the same
    results: every task is deterministic in its scene).  A report runs a dozen small jobs of
    tasks, and each started its processes anew: about 2.6 s of CPU each to import the project
    and load its compiled code (measured on 2026-12-22).  Nested blocks use the outermost pool."""
    global _SHARED
    if _SHARED is not None:
        yield
        return
    _SHARED = _SharedPool(_jobs(jobs))
    try:
        yield
    finally:
        pool, _SHARED = _SHARED, None
        pool.discard()


def _label(out_dir, root) -> str:
    try:
        return str(Path(out_dir).relative_to(root)) if root else str(out_dir)
    except ValueError:
        return str(out_dir)


def _check_main_guard(what: str):
    """Worker processes are spawned: each imports the __main__ script again.  A script that
    calls this at its top level, without ``if __name__ == "__main__":``, would start the job
    again in every worker; refuse that before any process starts."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or not path or getattr(main, "__spec__", None) is not None:
        return  # an interactive session, a notebook, or python -m (guarded modules)
    f = sys._getframe(1)
    while f is not None and not (f.f_globals is main.__dict__ and f.f_code.co_name == "<module>"):
        f = f.f_back
    if f is None:
        return
    try:
        tree = ast.parse(Path(path).read_text())
    except (OSError, SyntaxError, ValueError):
        return
    line = f.f_lineno
    for stmt in tree.body:
        if stmt.lineno <= line <= (stmt.end_lineno or stmt.lineno):
            if isinstance(stmt, ast.If) and _is_main_test(stmt.test):
                return
            break
    raise UsageError(f"{what} with more than one process spawns workers that run the script "
                     f"{path} again from its top; put the call under 'if __name__ == \"__main__\":' "
                     "or pass jobs=1")


def _is_main_test(test) -> bool:
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s.id for s in sides if isinstance(s, ast.Name)]
    consts = [s.value for s in sides if isinstance(s, ast.Constant)]
    return names == ["__name__"] and consts == ["__main__"]


def _progress_line(done, total, reused, t0, todo_done):
    elapsed = _time.perf_counter() - t0
    left = ""
    if todo_done > 0 and done < total:
        left = f", about {elapsed / todo_done * (total - done):.0f} s left"
    sys.stderr.write(f"\r\033[K{done} of {total} runs done"
                     + (f" ({reused} reused)" if reused else "") + f", {elapsed:.0f} s{left}")
    sys.stderr.flush()


def run_tasks(tasks: list[tuple], executor: Executor | None = None, jobs: int | None = None,
              force: bool = False, progress: bool = False):
    """Run (scene_dict, out_dir, engine, checkpoint_every) tasks; returns their out_dirs.

    Before anything runs every folder is checked (:func:`task_status`): one that holds another
    scene's run or checkpoint raises :class:`StaleResult` naming the differing fields, unless
    ``force`` (then it is rerun).  ``progress``: a line on stderr, runs done of all and time
    left.  Ctrl-C raises :class:`TasksInterrupted` once the running tasks have checkpointed
    (no pending one starts).  A task that fails raises its error; tasks that end in an
    inelastic collapse raise :class:`TasksCollapsed` after the others have finished."""
    tasks = [tuple(t) + (None,) * (4 - len(t)) if len(t) < 4 else tuple(t) for t in tasks]
    outs = [str(t[1]) for t in tasks]
    root = os.path.commonpath(outs) if len(outs) > 1 else str(Path(outs[0]).parent) if outs else ""
    todo, reused, stale = [], 0, []
    for t in tasks:
        sc = scene_from_dict(t[0])
        status, why = task_status(sc, t[1], t[2])
        if status == "done":
            reused += 1
        else:
            if status == "stale":
                stale.append((t, why))
            todo.append(t)
    if stale and not force:
        (t, why), more = stale[0], len(stale) - 1
        others = f" (and {more} other run{'s' if more > 1 else ''})" if more else ""
        raise StaleResult(f"{_label(t[1], root)}: {why}{others}; use --force to rerun")
    from .cluster import is_client
    remote = executor is not None and is_client(executor)
    workers = min(_jobs(jobs), len(todo)) if executor is None else None
    if not remote:
        _check_memory(todo, workers or 1)
    pool = executor is None and workers > 1
    if pool:
        _check_main_guard("run_tasks")
    t0 = _time.perf_counter()
    total, done = len(tasks), reused
    show = progress and total > 1
    if show:
        _progress_line(done, total, reused, t0, 0)
    try:
        if remote:
            _run_on_cluster(executor, todo, force, tasks, show, total, reused, t0)
        elif executor is None and not pool:
            for t in todo:
                try:
                    run_task(*t, force=force)
                except InelasticCollapse:
                    pass  # written; reported with the others below
                except (KeyboardInterrupt, Interrupted):
                    raise _interrupted(tasks) from None
                done += 1
                if show:
                    _progress_line(done, total, reused, t0, done - reused)
        else:
            _run_in(executor, workers, todo, force, tasks, show, total, reused, t0)
    finally:
        if show:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()
    collapsed = [t[1] for t in tasks if _stopped_by(t[1]) == "inelastic_collapse"]
    if collapsed:
        names = ", ".join(_label(c, root) for c in collapsed[:5]) + (", ..." if len(collapsed) > 5 else "")
        raise TasksCollapsed(f"inelastic collapse in {len(collapsed)} of {total} runs ({names}); "
                             "their samples up to the collapse and the reason are in their energies.csv "
                             "and run.json; the t_c model (scene field contact_time > 0) avoids it",
                             collapsed)
    return outs


def remote_inputs(todo, force: bool, resume: bool = True) -> list:
    """For tasks that go to a cluster: clear the folders of stale runs (only reached with
    ``force``) and return, per task, the bytes of this very run's checkpoint to resume from
    (None: from the start; always None without ``resume``)."""
    out = []
    for t in todo:
        folder = Path(t[1])
        status, _ = task_status(scene_from_dict(t[0]), folder, t[2])
        if status == "stale":
            if not force:
                raise StaleResult(f"{folder}: stale; use --force to rerun")
            _clear(folder)
        out.append((folder / CHECKPOINT).read_bytes() if resume and status == "resume" else None)
    return out


def _check_memory(todo, workers: int):
    """Refuse, before anything runs, tasks of which ``workers`` at once would not fit in the
    memory available here (:mod:`roughgas.memory`): the largest, as many times as run at once."""
    from .memory import check, estimate
    if not todo:
        return
    need = [(estimate(scene_from_dict(t[0]), t[2]), i) for i, t in enumerate(todo)]
    _, i = max(need)   # estimate() remembers the scenes it has seen: an ensemble costs one
    t = todo[i]
    check(scene_from_dict(t[0]), t[2], min(workers, len(todo)),
          f"{len(todo)} runs" if len(todo) > 1 else "the run")


def _run_on_cluster(client, todo, force, tasks, show, total, reused, t0):
    """The tasks on a dask cluster (:func:`roughgas.cluster.run_remote`); Ctrl-C cancels the
    tasks not yet finished (their folders keep what they held: a checkpoint resumes)."""
    from .cluster import run_remote
    progress = (lambda n: _progress_line(reused + n, total, reused, t0, n)) if show else None
    try:
        run_remote(client, todo, remote_inputs(todo, force), progress=progress)
    except (KeyboardInterrupt, Interrupted):
        raise _interrupted(tasks) from None


def _run_in(executor, workers, todo, force, tasks, show, total, reused, t0):
    own = executor is None
    stop = None
    shared = _SHARED if own and _SHARED is not None and _SHARED.workers >= workers else None
    if shared is not None:
        ex, stop = shared.get()
    elif own:
        ex, stop = _own_pool(workers)
    else:
        ex = executor
    done = reused
    futures = []
    try:
        for t in todo:
            futures.append(ex.submit(_pool_task, t, force) if own else ex.submit(run_task, *t, force=force))
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in finished:
                exc = f.exception()
                if exc is not None and not isinstance(exc, InelasticCollapse):
                    if isinstance(exc, (KeyboardInterrupt, Interrupted)):
                        raise KeyboardInterrupt
                    raise exc
                if own and f.result() is None:  # a worker saw Ctrl-C before the parent did
                    raise KeyboardInterrupt
                done += 1
            if show:
                _progress_line(done, total, reused, t0, done - reused)
    except KeyboardInterrupt:
        _stop_all(ex, futures, stop, own)
        if shared is not None:
            shared.discard()
        raise _interrupted(tasks) from None
    except BaseException:
        _stop_all(ex, futures, stop, own, interrupt=False)
        if shared is not None:
            shared.discard()
        raise
    finally:
        if own and shared is None:
            ex.shutdown(wait=True, cancel_futures=True)


def _stop_all(ex, futures, stop, own, interrupt=True):
    """Cancel the pending tasks; ask the running ones to checkpoint (SIGINT, again every half
    second, since a worker may be between tasks) and wait for them."""
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        if stop is not None:
            stop.set()
        for f in futures:
            f.cancel()
        if not own:
            return
        deadline = _time.monotonic() + 120.0
        running = [f for f in futures if not f.done()]
        while running and _time.monotonic() < deadline:
            if interrupt:
                for p in list(getattr(ex, "_processes", {}).values()):
                    try:
                        os.kill(p.pid, signal.SIGINT)
                    except (OSError, AttributeError):
                        pass
            wait(running, timeout=0.5)
            running = [f for f in running if not f.done()]
        if running:  # a worker that does not answer: stop it (its last checkpoint stays)
            for p in list(getattr(ex, "_processes", {}).values()):
                p.terminate()
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)


def _stopped_by(out_dir):
    try:
        return json.loads((Path(out_dir) / "run.json").read_text()).get("stopped_by")
    except (OSError, ValueError, AttributeError):
        return None


def _interrupted(tasks) -> TasksInterrupted:
    finished = [t[1] for t in tasks if (Path(t[1]) / "energies.csv").exists()]
    checkpointed = [t[1] for t in tasks if not (Path(t[1]) / "energies.csv").exists()
                    and (Path(t[1]) / CHECKPOINT).exists()]
    return TasksInterrupted(finished, checkpointed, len(tasks))


def ensemble_table(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """Mean and standard error over seeds at each sample time, only at the sample times that
    every seed reached.

    The honest form: when seeds stop at a temperature, they stop at different times, and a
    mean over the seeds still running would be biased towards the slow coolers (down to one
    seed, without an error bar).  So every row averages all ``len(frames)`` seeds (the column
    ``seeds`` says how many; it is the same in every row), and the table ends at the last
    sample time of the seed that stopped first; later samples stay in each seed's own
    energies.csv.  The seeds of one ensemble share their sample times (the same scene but the
    seed); a table of frames whose times differ is refused."""
    if not frames:
        raise ValueError("ensemble_table needs at least one seed")
    n = min(len(f) for f in frames)
    m = len(frames)
    t = frames[0]["t"].to_numpy()[:n]
    for f in frames[1:]:
        if not np.array_equal(f["t"].to_numpy()[:n], t):
            raise ValueError("the seeds of an ensemble must share their sample times")
    T = np.array([f["T"].to_numpy()[:n] for f in frames], dtype=float).reshape(m, n)
    R = np.array([f["R"].to_numpy()[:n] for f in frames], dtype=float).reshape(m, n)
    c = np.array([f["collisions_per_particle"].to_numpy()[:n] for f in frames], dtype=float).reshape(m, n)

    def sem(a):
        if m < 2:
            return np.full(n, math.nan)
        return a.std(axis=0, ddof=1) / math.sqrt(m)

    rows = {"t": t, "tau": frames[0]["tau"].to_numpy()[:n], "T_mean": T.mean(axis=0), "T_sem": sem(T),
            "R_mean": R.mean(axis=0), "R_sem": sem(R), "collisions_per_particle_mean": c.mean(axis=0),
            "seeds": np.full(n, m, dtype=int)}
    return pd.DataFrame(rows, columns=ENSEMBLE_COLUMNS)


def run_ensemble(scene: Scene, seeds: list[int], out: Path, engine: str = "fast",
                 jobs: int | None = None, executor: Executor | None = None,
                 checkpoint_every: float | None = None, force: bool = False,
                 progress: bool = False) -> pd.DataFrame:
    """Run the scene for every seed into out/seed-<k>/ and write out/ensemble.csv
    (:func:`ensemble_table`).  Reuse and ``force``: as :func:`run_tasks`."""
    out = Path(out)
    if engine not in ENGINES:
        raise UsageError(f"unknown engine {engine!r}; choose one of {', '.join(ENGINES)}")
    seeds = list(seeds)
    if not seeds:
        raise UsageError("an ensemble needs at least one seed")
    tasks = [(scene.replace(seed=s).to_dict(), str(out / f"seed-{s}"), engine, checkpoint_every)
             for s in seeds]
    run_tasks(tasks, executor, jobs, force=force, progress=progress)
    table = ensemble_table([pd.read_csv(out / f"seed-{s}" / "energies.csv") for s in seeds])
    write_atomic(out / "ensemble.csv", table.to_csv(index=False, float_format="%.17g"))
    return table


# ---- sweeps ---------------------------------------------------------------------------------
SWEEP_FIELDS = ("engine", "grid", "out", "scene", "seeds", "set")


def load_sweep(path: str | Path, force: bool = False) -> dict:
    """A sweep file:

        scene = "scenes/2d_small.toml"      # relative to the sweep file
        seeds = "1-4"                       # a string: "1-4", "1,3,5-8" or "3"
        engine = "fast"                     # optional: a name of roughgas.engines.ENGINES
        [grid]                              # every combination of these scene fields
        tangential_restitution = [-1, -0.5, 0, 0.5, 1]
        restitution = [0.99, 0.6]
        [set]                               # fixed overrides, as --set
        "stop.temperature" = 1e-2

    Every field is validated before anything runs.  ``force``: :func:`run_sweep` reruns
    points whose folders hold runs of another scene (kept in the returned spec)."""
    p = Path(path)
    try:
        spec = tomllib.loads(read_text_file(p, "sweep file"))
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"sweep file {p} is not valid TOML: {e}") from None
    unknown = sorted(set(spec) - set(SWEEP_FIELDS))
    if unknown:
        raise SceneError(f"unknown sweep field '{unknown[0]}'; known: {', '.join(SWEEP_FIELDS)}")
    if "scene" not in spec or not isinstance(spec.get("grid"), dict) or not spec["grid"]:
        raise SceneError(f"sweep file {p} needs 'scene' and a non-empty [grid] table")
    if not isinstance(spec["scene"], str) or not spec["scene"]:
        raise SceneError(f"sweep field 'scene' = {spec['scene']!r}: must be the path of a scene "
                         "file, as a string")
    engine = spec.get("engine", "fast")
    if not isinstance(engine, str) or engine not in ENGINES:
        raise SceneError(f"sweep field 'engine' = {engine!r}: must be one of {', '.join(ENGINES)}")
    seeds = spec.get("seeds", "1")
    if not isinstance(seeds, str):
        hint = (f'write "1-{seeds}" (seeds 1 to {seeds}) or "{seeds}" (seed {seeds} only)'
                if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds >= 1
                else 'write a string like "1-4" or "1,3,5-8"')
        raise SceneError(f"sweep field 'seeds' = {seeds!r}: must be a string; {hint}")
    if "out" in spec and not isinstance(spec["out"], str):
        raise SceneError(f"sweep field 'out' = {spec['out']!r}: must be a folder path, as a string")
    fixed = spec.get("set", {})
    if not isinstance(fixed, dict):
        raise SceneError(f"sweep field 'set' = {fixed!r}: must be a table of scene fields")
    for k, v in spec["grid"].items():
        if not isinstance(v, list) or not v:
            raise SceneError(f"sweep grid field '{k}' = {v!r}: must be a non-empty list")
        for i, a in enumerate(v):
            if any(_same(a, b) for b in v[:i]):
                raise SceneError(f"sweep grid field '{k}' = {v!r}: repeats the value {a!r}; "
                                 "each value must appear once")
    seed_list = parse_seeds(seeds, "sweep field 'seeds'")
    base = load_scene(p.parent / spec["scene"],
                      [f"{k}={_toml_value(v)}" for k, v in fixed.items()])
    points = []
    keys = list(spec["grid"])
    for values in itertools.product(*(spec["grid"][k] for k in keys)):
        d = base.to_dict()
        for k, v in zip(keys, values):
            _assign(d, k, v)
        scene_from_dict(d)  # validate every point before anything runs
        points.append((dict(zip(keys, values)), d))
    dirs = [_point_dir(pt) for pt, _ in points]
    if len(set(dirs)) != len(dirs):
        raise SceneError(f"sweep file {p}: two grid points share the folder name "
                         f"{next(x for x in dirs if dirs.count(x) > 1)!r}")
    return {"points": points, "keys": keys, "seeds": seed_list, "engine": engine,
            "out": spec.get("out"), "base": p.parent, "force": force}


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) \
            and not isinstance(b, bool):
        return float(a) == float(b)
    return a == b


def _toml_value(v):
    import tomli_w
    return tomli_w.dumps({"v": v}).split("=", 1)[1].strip()


def _assign(d, key, value):
    if "." in key:
        a, b = key.split(".", 1)
        d[a] = {**d.get(a, {}), b: value}
    else:
        d[key] = value


def _point_dir(point: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in point.items())


def sweep_tasks(spec: dict, out: Path) -> tuple[list, list]:
    """The tasks of a sweep and, for each, (point, seed, folder)."""
    out = Path(out)
    tasks, index = [], []
    for point, d in spec["points"]:
        for s in spec["seeds"]:
            folder = out / _point_dir(point) / f"seed-{s}"
            tasks.append(({**d, "seed": s}, str(folder), spec["engine"], None))
            index.append((point, s, folder))
    return tasks, index


def run_sweep(spec: dict, out: Path, executor: Executor | None = None,
              jobs: int | None = None, force: bool | None = None,
              progress: bool = False) -> pd.DataFrame:
    """Run every grid point and seed (skipping finished ones and resuming checkpointed ones,
    of exactly the same scene, engine and code; others are refused, or rerun with ``force``,
    default: the spec's) and write out/results.csv: one tidy table, grid fields and seed
    first."""
    out = Path(out)
    tasks, index = sweep_tasks(spec, out)
    run_tasks(tasks, executor, jobs, force=spec.get("force", False) if force is None else force,
              progress=progress)
    frames = []
    for point, s, folder in index:
        f = pd.read_csv(folder / "energies.csv")
        for k in reversed(spec["keys"]):
            f.insert(0, k, point[k])
        f.insert(len(spec["keys"]), "seed", s)
        frames.append(f)
    table = pd.concat(frames, ignore_index=True)
    write_atomic(out / "results.csv", table.to_csv(index=False, float_format="%.17g"))
    return table
