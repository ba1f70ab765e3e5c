"""Tasks on a dask cluster: ``--scheduler ADDRESS`` of ``roughgas run --seeds``, ``sweep`` and
``report``.

One abstraction: :func:`connect` turns a scheduler spec into a ``dask.distributed`` client, and
:func:`run_remote` runs tasks (one scene into one folder, as :func:`roughgas.ensemble.run_task`)
on its workers.  The spec is

* ``tcp://host:port`` (or any address dask knows, ``tls://...``): a running scheduler;
* the path of a scheduler file (``dask scheduler --scheduler-file FILE``);
* ``local:N``: a local cluster of N worker processes, one thread each, started here and closed
  at the end.

Workers need no shared file system.  A worker runs its task in a temporary folder of its own
and returns the files the run wrote (energies.csv, run.json, scene.toml, distributions.csv,
the snapshots); this process writes them into the task's folder, each through a temporary file
and a rename, run.json before energies.csv, so a folder holds a whole run or none.  A task
that resumes sends its checkpoint along.  Which tasks run, and which are reused or refused,
is decided here before anything is submitted, exactly as with ``--jobs``
(:func:`roughgas.ensemble.run_tasks`).

Every task is deterministic in its scene, so the files are byte for byte those of ``--jobs 1``
whatever the number of workers (run.json's ``compile_seconds``, ``run_seconds`` and
``wall_seconds`` are measured times and differ from any run to the next, local or not).  A
worker that dies in the middle of a task costs that task a rerun on another worker: the
scheduler hands it on (up to its ``allowed-failures``), nothing else is lost.  Each worker's
code must be this code: a worker whose fingerprint of the engine's sources differs is refused
before any task is submitted.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import time as _time
from pathlib import Path

from .errors import UsageError

__all__ = ["connect", "run_remote", "remote_task", "is_client", "workers", "parse_scheduler"]

#: seconds to wait for a scheduler (and for the workers of local:N) before giving up
CONNECT_TIMEOUT = 30.0

#: the most worker processes of ``local:N``
MAX_LOCAL_WORKERS = 256


def parse_scheduler(spec: str) -> tuple[str, object]:
    """("local", N), ("address", ADDRESS) or ("file", PATH); a UsageError for anything else."""
    if not isinstance(spec, str) or not spec.strip():
        raise UsageError("--scheduler needs an address (tcp://host:port), a scheduler file or local:N")
    spec = spec.strip()
    if spec.startswith("local:"):
        n = spec[len("local:"):]
        if not n.isdigit() or not 1 <= int(n) <= MAX_LOCAL_WORKERS:
            raise UsageError(f"--scheduler {spec}: local:N needs N worker processes from 1 to "
                             f"{MAX_LOCAL_WORKERS}")
        return "local", int(n)
    if "://" in spec:
        return "address", spec
    if Path(spec).is_file():
        return "file", spec
    raise UsageError(f"--scheduler {spec}: neither an address (tcp://host:port), nor a scheduler "
                     "file that exists, nor local:N")


def _distributed():
    try:
        import distributed
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed: pip install 'roughgas[distributed]'") from None
    return distributed


@contextlib.contextmanager
def connect(spec: str):
    """A ``distributed.Client`` for the spec (see the module docstring), closed at the end (and
    the local cluster with it).  Connection problems end in one UsageError line."""
    kind, value = parse_scheduler(spec)
    distributed = _distributed()
    import logging
    cluster = None
    try:
        if kind == "local":
            cluster = distributed.LocalCluster(n_workers=value, threads_per_worker=1, processes=True,
                                               dashboard_address=":0", silence_logs=logging.ERROR)
            client = distributed.Client(cluster, timeout=CONNECT_TIMEOUT)
        elif kind == "file":
            client = distributed.Client(scheduler_file=value, timeout=CONNECT_TIMEOUT)
        else:
            client = distributed.Client(value, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as e:
        if cluster is not None:
            cluster.close()
        raise UsageError(f"--scheduler {spec}: cannot connect: {e}") from None
    try:
        if kind == "local":
            client.wait_for_workers(value, timeout=CONNECT_TIMEOUT)
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def is_client(obj) -> bool:
    """Is obj a dask.distributed client (and not a concurrent.futures executor)?"""
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "scheduler_info")


def workers(client) -> int:
    """Worker threads of the cluster (each runs one task at a time)."""
    return max(1, sum(client.nthreads().values()))


def _fingerprints(engines):
    from .runner import code_fingerprint
    return {e: code_fingerprint(e) for e in engines}


def _check_workers(client, engines):
    here = _fingerprints(engines)
    there = client.run(_fingerprints, sorted(engines))
    for address, fps in there.items():
        diff = [e for e in engines if fps.get(e) != here[e]]
        if diff:
            raise UsageError(f"worker {address} runs other roughgas code (fingerprint of the "
                             f"{diff[0]} engine {fps.get(diff[0])}, here {here[diff[0]]}); "
                             "install the same version on every worker")


def _check_worker_memory(client, todo):
    """Refuse, before anything is submitted, a task larger than the memory limit of every
    worker (dask's memory_limit; a worker without one is not checked)."""
    from .core.scene import scene_from_dict
    from .memory import MemoryRefused, estimate, fmt_bytes
    limits = [w.get("memory_limit") or 0 for w in client.scheduler_info().get("workers", {}).values()]
    limits = [m for m in limits if m > 0]
    if not todo or not limits or len(limits) < len(client.scheduler_info().get("workers", {})):
        return
    need, i = max((estimate(scene_from_dict(t[0]), t[2]), i) for i, t in enumerate(todo))
    if need > max(limits):
        raise MemoryRefused(f"{todo[i][1]}: the run needs about {fmt_bytes(need)}, more than the "
                            f"memory limit of every worker of the cluster (at most {fmt_bytes(max(limits))}); "
                            "nothing was submitted")


# ---- worker side --------------------------------------------------------------------------------
def _collect(folder: Path) -> dict:
    files = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.name.startswith(".") and p.name != "checkpoint.npz":
            files[str(p.relative_to(folder))] = p.read_bytes()
    return files


def remote_task(scene_dict: dict, engine: str = "fast", checkpoint_every=None,
                checkpoint: bytes | None = None, extras: str | None = None) -> dict:
    """Run one task in a temporary folder of this worker and return what it wrote:
    ``{"files": {relative path: bytes}, "fingerprint": ..., "collapsed": bool}``.  ``checkpoint``:
    the bytes of the checkpoint to resume from; ``extras``: "distributions" or "snapshots" (the
    report's special runs, :mod:`roughgas.verification.report.runs`)."""
    from .core.scene import scene_from_dict
    from .core.trajectory import write_atomic
    from .runner import CHECKPOINT, InelasticCollapse, Runner, code_fingerprint, load_checkpoint
    sc = scene_from_dict(scene_dict)
    with tempfile.TemporaryDirectory(prefix="roughgas-task-") as tmp:
        out = Path(tmp)
        resume = None
        if checkpoint is not None:
            (out / CHECKPOINT).write_bytes(checkpoint)
            resume = load_checkpoint(out)
        else:
            write_atomic(out / "scene.toml", sc.to_toml())
        kwargs = {"distributions": True} if extras == "distributions" else \
            {"snapshots": True} if extras == "snapshots" else {}
        collapsed = False
        try:
            traj = Runner(sc, out, checkpoint_every=checkpoint_every, engine=engine, **kwargs).run(resume)
        except InelasticCollapse as e:
            traj, collapsed = e.trajectory, True
        traj.write(out)
        return {"files": _collect(out), "fingerprint": code_fingerprint(engine), "collapsed": collapsed}


# ---- client side --------------------------------------------------------------------------------
#: files written last, in this order: a folder with energies.csv holds the whole run
_LAST = ("run.json", "energies.csv")


def write_outputs(out_dir, files: dict):
    """Write a remote task's files into out_dir, each atomically, energies.csv last; remove the
    checkpoint the run has gone past."""
    from .core.trajectory import write_atomic
    out = Path(out_dir)
    order = sorted(files, key=lambda k: (_LAST.index(k) + 1) if k in _LAST else 0)
    for rel in order:
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, files[rel])
    (out / "checkpoint.npz").unlink(missing_ok=True)


def run_remote(client, todo, checkpoints=None, progress=None, extras: str | None = None):
    """Run the (scene_dict, out_dir, engine, checkpoint_every) tasks of ``todo`` on the cluster
    and write their outputs here.  ``checkpoints``: for each task the bytes of the checkpoint
    it resumes from, or None (the caller has decided, as :func:`roughgas.ensemble.run_tasks`
    does, what runs, resumes or is cleared); ``progress(n)``: called with the count of finished
    tasks.  KeyboardInterrupt cancels every task that has not finished."""
    distributed = _distributed()
    from .runner import code_fingerprint
    _check_workers(client, {t[2] for t in todo})
    _check_worker_memory(client, todo)
    checkpoints = [None] * len(todo) if checkpoints is None else list(checkpoints)
    futures = {}
    for t, ck in zip(todo, checkpoints):
        scene_dict, out_dir, engine, every = t
        f = client.submit(remote_task, scene_dict, engine, every, ck, extras, pure=False,
                          key=f"roughgas-{Path(out_dir).name}-{len(futures)}-{os.getpid()}-{_time.time_ns()}")
        futures[f] = t
    done = 0
    try:
        for f in distributed.as_completed(list(futures)):
            t = futures[f]
            res = f.result()
            if res["fingerprint"] != code_fingerprint(t[2]):
                raise UsageError(f"a worker ran other roughgas code for {t[1]}; install the same "
                                 "version on every worker")
            Path(t[1]).mkdir(parents=True, exist_ok=True)
            write_outputs(t[1], res["files"])
            done += 1
            if progress is not None:
                progress(done)
    except BaseException:
        client.cancel(list(futures))
        raise
