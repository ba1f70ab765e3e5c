"""Ensembles of seeds and sweeps over scene fields.

One abstraction: a *task* is one (scene, output folder) run; :func:`run_tasks` hands tasks to
any ``concurrent.futures.Executor`` (default: a local process pool over all cores; a
``dask.distributed`` client's ``get_executor()`` runs the same tasks on a cluster).  A task whose
folder already holds energies.csv is skipped; one that holds a checkpoint is resumed.  Every task
is deterministic in its scene, so results do not depend on the number or order of processes.
"""
from __future__ import annotations

import itertools
import math
import os
import tomllib
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from .core.scene import Scene, SceneError, load_scene, scene_from_dict
from .core.trajectory import write_atomic
from .runner import CHECKPOINT, InelasticCollapse, Runner, load_checkpoint

__all__ = ["parse_seeds", "run_task", "run_tasks", "ensemble_table", "run_ensemble",
           "load_sweep", "run_sweep"]

ENSEMBLE_COLUMNS = ["t", "tau", "T_mean", "T_sem", "R_mean", "R_sem",
                    "collisions_per_particle_mean", "seeds"]


def parse_seeds(spec: str) -> list[int]:
    """'1-16' or '1,3,5-8' -> a sorted list of distinct seeds."""
    seeds = set()
    try:
        for part in str(spec).split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds.update(range(lo, hi + 1))
            else:
                seeds.add(int(part))
    except ValueError:
        raise SceneError(f"--seeds takes a list like 1-16 or 1,3,5-8, got {spec!r}") from None
    if not seeds or min(seeds) < 0:
        raise SceneError(f"--seeds must name seeds >= 0, got {spec!r}")
    return sorted(seeds)


def run_task(scene_dict: dict, out_dir: str, engine: str = "fast",
             checkpoint_every: float | None = None) -> str:
    """Run one scene into out_dir (skip if done, resume if checkpointed).  Returns out_dir."""
    out = Path(out_dir)
    if (out / "energies.csv").exists():
        return out_dir
    sc = scene_from_dict(scene_dict)
    out.mkdir(parents=True, exist_ok=True)
    resume = load_checkpoint(out) if (out / CHECKPOINT).exists() else None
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


def default_executor(jobs: int | None = None) -> Executor:
    import multiprocessing as mp
    return ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1,
                               mp_context=mp.get_context("spawn"))


def run_tasks(tasks: list[tuple], executor: Executor | None = None, jobs: int | None = None):
    """Run (scene_dict, out_dir, engine, checkpoint_every) tasks; raise the first failure."""
    own = executor is None
    ex = default_executor(jobs) if own else executor
    try:
        futures = [ex.submit(run_task, *t) for t in tasks]
        return [f.result() for f in futures]
    finally:
        if own:
            ex.shutdown()


def ensemble_table(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """Mean and standard error over seeds at each sample time (rows where a seed stopped
    early count fewer seeds)."""
    n = max(len(f) for f in frames)
    rows = []
    for k in range(n):
        have = [f.iloc[k] for f in frames if len(f) > k]
        T = np.array([h["T"] for h in have])
        R = np.array([h["R"] for h in have])
        m = len(have)
        sem = (lambda a: float(a.std(ddof=1) / math.sqrt(m))) if m > 1 else (lambda a: math.nan)
        rows.append([have[0]["t"], have[0]["tau"], float(T.mean()), sem(T), float(R.mean()), sem(R),
                     float(np.mean([h["collisions_per_particle"] for h in have])), m])
    return pd.DataFrame(rows, columns=ENSEMBLE_COLUMNS)


def run_ensemble(scene: Scene, seeds: list[int], out: Path, engine: str = "fast",
                 jobs: int | None = None, executor: Executor | None = None,
                 checkpoint_every: float | None = None) -> pd.DataFrame:
    out = Path(out)
    tasks = [(scene.replace(seed=s).to_dict(), str(out / f"seed-{s}"), engine, checkpoint_every)
             for s in seeds]
    run_tasks(tasks, executor, jobs)
    table = ensemble_table([pd.read_csv(out / f"seed-{s}" / "energies.csv") for s in seeds])
    write_atomic(out / "ensemble.csv", table.to_csv(index=False, float_format="%.17g"))
    return table


# ---- sweeps ---------------------------------------------------------------------------------
def load_sweep(path: str | Path) -> dict:
    """A sweep file:

        scene = "scenes/2d_small.toml"      # relative to the sweep file
        seeds = "1-4"
        engine = "fast"                     # optional
        [grid]                              # every combination of these scene fields
        tangential_restitution = [-1, -0.5, 0, 0.5, 1]
        restitution = [0.99, 0.6]
        [set]                               # fixed overrides, as --set
        "stop.temperature" = 1e-2
    """
    p = Path(path)
    try:
        spec = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise SceneError(f"sweep file not found: {p}") from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"sweep file {p} is not valid TOML: {e}") from None
    unknown = sorted(set(spec) - {"scene", "seeds", "engine", "grid", "set", "out"})
    if unknown:
        raise SceneError(f"unknown sweep field '{unknown[0]}'; known: engine, grid, out, scene, seeds, set")
    if "scene" not in spec or not isinstance(spec.get("grid"), dict) or not spec["grid"]:
        raise SceneError(f"sweep file {p} needs 'scene' and a non-empty [grid] table")
    for k, v in spec["grid"].items():
        if not isinstance(v, list) or not v:
            raise SceneError(f"sweep grid field '{k}' = {v!r}: must be a non-empty list")
    base = load_scene(p.parent / spec["scene"],
                      [f"{k}={_toml_value(v)}" for k, v in spec.get("set", {}).items()])
    points = []
    keys = list(spec["grid"])
    for values in itertools.product(*(spec["grid"][k] for k in keys)):
        d = base.to_dict()
        for k, v in zip(keys, values):
            _assign(d, k, v)
        scene_from_dict(d)  # validate every point before anything runs
        points.append((dict(zip(keys, values)), d))
    return {"points": points, "keys": keys, "seeds": parse_seeds(spec.get("seeds", "1")),
            "engine": spec.get("engine", "fast"), "out": spec.get("out"),
            "base": p.parent}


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


def run_sweep(spec: dict, out: Path, executor: Executor | None = None,
              jobs: int | None = None) -> pd.DataFrame:
    """Run every grid point and seed (skipping finished ones, resuming checkpointed ones) and
    write out/results.csv: one tidy table, grid fields and seed first."""
    out = Path(out)
    tasks, index = [], []
    for point, d in spec["points"]:
        for s in spec["seeds"]:
            folder = out / _point_dir(point) / f"seed-{s}"
            tasks.append(({**d, "seed": s}, str(folder), spec["engine"], None))
            index.append((point, s, folder))
    run_tasks(tasks, executor, jobs)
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
