"""Runs with distributions: seed 1 of every ensemble of the section "What the Gaussian theory
leaves out" is run with ``distributions=True`` (it also writes distributions.csv), before the
ensembles themselves; likewise seed 1 of the large 2D system with ``snapshots=True`` (pictures
of the particles, section "The ladder").

One abstraction: :func:`run_distribution_tasks` runs such tasks in a pool of processes.  A
run with distributions is the same run (the histograms do not touch the dynamics), and its
folder holds what :func:`roughgas.ensemble.run_task` writes, so the ensemble then reuses it;
a folder that already holds this very run with its distributions.csv is reused here, one of
another scene, engine or code version is refused as in :func:`roughgas.ensemble.run_tasks`.
"""
from __future__ import annotations

from pathlib import Path

from ...core.scene import scene_from_dict
from ...core.trajectory import write_atomic
from ...ensemble import CHECKPOINT, RUN_FILES, StaleResult, default_executor, task_status
from ...runner import Runner

__all__ = ["run_distribution_task", "run_distribution_tasks"]


def _has_extras(out: Path, snapshots: bool) -> bool:
    """The run's folder holds what the special run adds: distributions.csv, or its snapshots."""
    if snapshots:
        return (out / "snapshots").is_dir() and any((out / "snapshots").glob("*.png"))
    return (out / "distributions.csv").exists()


def run_distribution_task(scene_dict: dict, out_dir: str, engine: str = "fast", checkpoint_every=None,
                          force: bool = False, snapshots: bool = False) -> str:
    """One run with distributions (or, with ``snapshots``, with pictures of the particles)."""
    out = Path(out_dir)
    sc = scene_from_dict(scene_dict)
    status, why = task_status(sc, out, engine)
    if status == "done" and _has_extras(out, snapshots):
        return out_dir
    if status == "stale":
        if not force:
            raise StaleResult(f"{out}: {why}; use --force to rerun")
        for name in RUN_FILES:
            (out / name).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / CHECKPOINT).unlink(missing_ok=True)   # run from the start: the histograms begin at t = 0
    write_atomic(out / "scene.toml", sc.to_toml())
    traj = (Runner(sc, out, engine=engine, snapshots=True) if snapshots else
            Runner(sc, out, engine=engine, distributions=True)).run()
    traj.write(out)
    return out_dir


def run_distribution_tasks(tasks, jobs=None, force: bool = False, snapshots: bool = False,
                           executor=None) -> list[str]:
    """Run (scene_dict, out_dir, engine, checkpoint_every) tasks with distributions (with
    ``snapshots``: with pictures of the particles instead); ``executor``: a dask.distributed
    client (:func:`roughgas.cluster.run_remote`) instead of local processes."""
    todo = [t for t in tasks if not (task_status(scene_from_dict(t[0]), t[1], t[2])[0] == "done"
                                     and _has_extras(Path(t[1]), snapshots))]
    if not todo:
        return [t[1] for t in tasks]
    stale = [(t, why) for t in todo for st, why in [task_status(scene_from_dict(t[0]), t[1], t[2])]
             if st == "stale"]
    if stale and not force:
        raise StaleResult(f"{stale[0][0][1]}: {stale[0][1]}; use --force to rerun")
    if executor is not None:
        from ...cluster import run_remote
        from ...ensemble import remote_inputs
        todo = [tuple(t) + (None,) * (4 - len(t)) for t in todo]
        # from t = 0 always: the histograms and pictures begin there
        run_remote(executor, todo, remote_inputs(todo, force=True, resume=False),
                   extras="snapshots" if snapshots else "distributions")
    elif (jobs or 2) == 1 or len(todo) == 1:
        for t in todo:
            run_distribution_task(*t, force=force, snapshots=snapshots)
    else:
        with default_executor(jobs) as ex:
            for f in [ex.submit(run_distribution_task, *t, force=force, snapshots=snapshots) for t in todo]:
                f.result()
    return [t[1] for t in tasks]
