"""Ensembles, sweeps and report runs on a dask cluster (roughgas.cluster): a real local cluster of
worker processes, files byte for byte those of --jobs 1, a worker killed in the middle of a task,
workers without a shared file system."""
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="the test extra installs dask.distributed")

from roughgas.cli import main  # noqa: E402
from roughgas.cluster import parse_scheduler, remote_task  # noqa: E402
from roughgas.core.scene import load_scene  # noqa: E402
from roughgas.ensemble import run_ensemble  # noqa: E402
from roughgas.errors import UsageError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--set", "particles=300", "--set", "stop.temperature=0.05"]
#: measured times, the only fields of run.json that differ between two runs of one task
TIMES = ("compile_seconds", "run_seconds", "wall_seconds")


def files(folder: Path) -> dict:
    """Every file under folder: bytes, run.json without its measured times."""
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            data = p.read_bytes()
            if p.name == "run.json":
                meta = json.loads(data)
                for k in TIMES:
                    meta.pop(k)
                data = json.dumps(meta, sort_keys=True).encode()
            out[str(p.relative_to(folder))] = data
    return out


@pytest.fixture(scope="module")
def scheduler():
    """One local cluster of 2 worker processes for the module: its scheduler's address."""
    import logging
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


def test_ensemble_and_sweep_on_a_cluster_are_those_of_one_process(tmp_path, scheduler):
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(["run", "--out", str(one), "--quiet", "--seeds", "1-4", "--jobs", "1", *SMALL]) == 0
    # local:2 starts (and closes) a cluster of its own
    assert main(["run", "--out", str(two), "--quiet", "--seeds", "1-4", "--scheduler", "local:2", *SMALL]) == 0
    a, b = files(one), files(two)
    assert sorted(a) == sorted(b) and len(a) == 4 * 3 + 1      # energies, run.json, scene; ensemble.csv
    assert a == b
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'scene = "{ROOT / "scenes" / "2d_small.toml"}"\nseeds = "1"\n'
                     '[grid]\nrestitution = [0.9, 0.8]\n[set]\nparticles = 100\n"stop.temperature" = 0.3\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "s1"), "--quiet", "--jobs", "1"]) == 0
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "s2"), "--quiet", "--scheduler", scheduler]) == 0
    a, b = files(tmp_path / "s1"), files(tmp_path / "s2")
    assert "results.csv" in a and len(a) == 2 * 3 + 1 and a == b
    # rerunning through the cluster reuses every finished run (nothing is rewritten)
    stamp = {p: p.stat().st_mtime_ns for p in two.rglob("energies.csv")}
    assert main(["run", "--out", str(two), "--quiet", "--seeds", "1-4", "--scheduler", scheduler, *SMALL]) == 0
    assert {p: p.stat().st_mtime_ns for p in two.rglob("energies.csv")} == stamp


def test_a_killed_worker_costs_its_task_a_rerun_and_nothing_else(tmp_path, scheduler):
    # a task of a second or more, so that the kill falls into its middle
    scene = load_scene(ROOT / "scenes" / "2d_small.toml",
                       ["particles=3000", "stop.temperature=1e-9", "stop.collisions_per_particle=150"])
    seeds = [1, 2]
    ref = tmp_path / "ref"
    t0 = time.perf_counter()
    run_ensemble(scene, seeds, ref, jobs=1)
    per_task = (time.perf_counter() - t0) / len(seeds)
    assert per_task > 0.3, f"the task must last long enough to be killed in its middle ({per_task:.2f} s)"
    out = tmp_path / "cluster"
    with distributed.Client(scheduler) as client:
        pids = client.run(os.getpid)
        errors = []
        job = threading.Thread(target=lambda: _run(errors, scene, seeds, out, client))
        job.start()
        victim = None
        deadline = time.monotonic() + 120
        while victim is None and time.monotonic() < deadline and job.is_alive():
            busy = {w: ks for w, ks in client.processing().items() if ks}
            if busy:
                victim = next(iter(busy))
                time.sleep(0.3 * per_task)          # well inside the task
                assert client.processing().get(victim), "the task ended before the kill; make it longer"
                os.kill(pids[victim], signal.SIGKILL)
            time.sleep(0.02)
        job.join(timeout=300)
        assert victim is not None and not job.is_alive() and not errors, errors
        with pytest.raises(ProcessLookupError):
            os.kill(pids[victim], 0)
    assert files(ref) == files(out)


def _run(errors, scene, seeds, out, client):
    try:
        run_ensemble(scene, seeds, out, executor=client)
    except BaseException as e:   # reported by the test thread
        errors.append(repr(e))


def test_a_remote_task_returns_its_files_and_needs_no_folder_of_ours(tmp_path):
    scene = load_scene(ROOT / "scenes" / "2d_small.toml", ["particles=100", "stop.temperature=0.3"])
    res = remote_task(scene.to_dict(), "fast")
    assert set(res["files"]) == {"energies.csv", "run.json", "scene.toml"} and not res["collapsed"]
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("spec", ["", "local:0", "local:x", "host:8786", str(Path("no") / "such-file")])
def test_a_wrong_scheduler_is_one_line_before_anything_runs(spec, tmp_path, capsys):
    with pytest.raises(UsageError):
        parse_scheduler(spec)
    out = tmp_path / "o"
    rc = main(["run", "--out", str(out), "--seeds", "1-2", "--scheduler", spec, *SMALL])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--scheduler" in err
    assert not out.exists()


def test_scheduler_with_jobs_or_without_seeds_is_refused(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path / "a"), "--seeds", "1-2", "--jobs", "2",
                 "--scheduler", "local:2", *SMALL]) == 2
    assert "exclude each other" in capsys.readouterr().err
    assert main(["run", "--out", str(tmp_path / "b"), "--scheduler", "local:2", *SMALL]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_the_reports_special_runs_on_a_cluster_are_those_of_one_process(tmp_path, scheduler):
    """Seed 1 of the Gaussian section (with distributions.csv) and of the large 2D system (with
    pictures of the particles), as roughgas report --scheduler runs them."""
    from roughgas.verification.report.runs import run_distribution_tasks
    scene = load_scene(ROOT / "scenes" / "2d_small.toml", ["particles=200", "stop.temperature=0.3"])
    for snapshots in (False, True):
        here, there = tmp_path / f"here-{snapshots}", tmp_path / f"there-{snapshots}"
        run_distribution_tasks([(scene.to_dict(), str(here), "fast", None)], jobs=1, snapshots=snapshots)
        with distributed.Client(scheduler) as client:
            run_distribution_tasks([(scene.to_dict(), str(there), "fast", None)], snapshots=snapshots,
                                   executor=client)
        a, b = files(here), files(there)
        extra = [k for k in a if k.startswith("snapshots/")] if snapshots else ["distributions.csv"]
        assert extra and all(k in a for k in extra) and a == b
