"""roughgas.ensemble.shared_pool: the jobs of tasks in its block share one pool of processes, with
the same results as pools of their own; a job that fails throws the pool away and the next one
starts a new one."""
from pathlib import Path

import pytest

from roughgas import ensemble
from roughgas.core.scene import scene_from_dict
from roughgas.ensemble import run_tasks, shared_pool


def _tasks(root: Path, seeds, beta=0.0):
    d = dict(dimension=2, particles=60, volume_fraction=0.25, restitution=0.9,
             tangential_restitution=beta, equilibration=2,
             stop={"collisions_per_particle": 5.0, "temperature": 1e-6, "time": 1e9})
    sc = scene_from_dict(d)
    return [(sc.replace(seed=s).to_dict(), str(root / f"seed-{s}"), "fast", None) for s in seeds]


def _pids():
    return set(ensemble._SHARED.ex._processes) if ensemble._SHARED.ex is not None else set()


def test_jobs_in_a_shared_pool_use_the_same_processes_and_give_the_same_runs(tmp_path):
    own = run_tasks(_tasks(tmp_path / "own", (1, 2, 3)), jobs=2)
    with shared_pool(2):
        first = run_tasks(_tasks(tmp_path / "shared", (1, 2)), jobs=2)
        pids = _pids()
        second = run_tasks(_tasks(tmp_path / "shared", (3,)) + _tasks(tmp_path / "more", (4,)), jobs=2)
        assert len(pids) == 2 and _pids() == pids       # no process started for the second job
    assert ensemble._SHARED is None
    for a, b in zip(own, first + second[:1]):
        assert (Path(a) / "energies.csv").read_bytes() == (Path(b) / "energies.csv").read_bytes()


def test_a_failed_job_throws_the_shared_pool_away(tmp_path):
    good = _tasks(tmp_path / "a", (1, 2))
    (tmp_path / "b").write_text("a file where the runs' folder would be")
    bad = _tasks(tmp_path / "b", (1, 2))     # the workers fail to create their folders
    with shared_pool(2):
        run_tasks(good, jobs=2)
        pids = _pids()
        with pytest.raises(OSError):
            run_tasks(bad, jobs=2)
        assert ensemble._SHARED.ex is None               # discarded: its workers were told to stop
        run_tasks(_tasks(tmp_path / "c", (1, 2)), jobs=2)
        assert _pids() and not _pids() & pids
