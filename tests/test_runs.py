"""Runs users can trust: interrupt and resume bit for bit, checkpoints, ensembles, sweeps,
progress, clear errors that lose nothing."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from conftest import stderr_on_a_terminal
from roughgas.cli import main

SMALL = ["--set", "particles=300", "--set", "stop.temperature=0.05"]


def cli(args, capsys=None):
    rc = main(args)
    if capsys is not None:
        out, err = capsys.readouterr()
        return rc, out, err
    return rc


def test_interrupt_then_resume_is_bit_identical(tmp_path, monkeypatch, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli(["run", "--out", str(b), "--quiet", *SMALL]) == 0
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "2000")
    rc, _, err = cli(["run", "--out", str(a), *SMALL], capsys)
    assert rc == 130 and "checkpoint" in err
    assert (a / "checkpoint.npz").exists() and not (a / "energies.csv").exists()
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    assert cli(["resume", str(a), "--quiet"]) == 0
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()
    assert not (a / "checkpoint.npz").exists()
    assert json.loads((a / "run.json").read_text())["resumed"] is True


def _long_run(out, extra=()):
    """A run of about 2 10^6 collisions: several seconds, long enough to be interrupted 1.5 s
    after it has started (800 000 collisions were not, once the engine got faster)."""
    return subprocess.Popen(
        [sys.executable, "-m", "roughgas", "run", "--out", str(out), "--quiet",
         "--set", "particles=6000", "--set", "stop.temperature=1e-6",
         "--set", "stop.collisions_per_particle=700", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(path, proc, timeout=120):
    t0 = time.time()
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.05)


def test_ctrl_c_writes_a_checkpoint_and_resume_matches(tmp_path):
    """A real SIGINT to a real process: exit code 130 and a checkpoint; the resumed run writes
    the same energies.csv as an uninterrupted one."""
    a, b = tmp_path / "a", tmp_path / "b"
    # the variant compiled and on disk first, so that 1.5 s after the start the run is in its
    # event loop (a Ctrl-C during compilation is answered at once, with nothing to resume)
    subprocess.run([sys.executable, "-m", "roughgas", "run", "--out", str(tmp_path / "warm"),
                    "--quiet", "--set", "particles=300", "--set", "stop.collisions_per_particle=1"],
                   check=True)
    p = _long_run(a)
    _wait_for(a / "scene.toml", p)
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert (a / "checkpoint.npz").exists() and not (a / "energies.csv").exists()
    assert subprocess.run([sys.executable, "-m", "roughgas", "resume", str(a), "--quiet"]).returncode == 0
    q = _long_run(b)
    q.communicate(timeout=300)
    assert q.returncode == 0
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()


def test_periodic_checkpoints_survive_a_crash(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    p = _long_run(a, ["--checkpoint-every", "20"])
    _wait_for(a / "checkpoint.npz", p)
    p.kill()  # SIGKILL: no handler runs; only the periodic checkpoint is left
    p.communicate()
    assert subprocess.run([sys.executable, "-m", "roughgas", "resume", str(a), "--quiet"]).returncode == 0
    q = _long_run(b)
    q.communicate(timeout=300)
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()


def test_bad_checkpoints_are_refused(tmp_path, monkeypatch, capsys):
    a = tmp_path / "a"
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "500")
    assert cli(["run", "--out", str(a), "--quiet", *SMALL]) == 130
    capsys.readouterr()  # the interrupted run's own message
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    good = (a / "checkpoint.npz").read_bytes()
    # a changed scene
    scene = (a / "scene.toml").read_text()
    (a / "scene.toml").write_text(scene.replace("restitution = 0.99", "restitution = 0.98"))
    rc, _, err = cli(["resume", str(a)], capsys)
    assert rc == 2 and "differs" in err and len(err.strip().splitlines()) == 1
    (a / "scene.toml").write_text(scene)
    # another version
    with np.load(a / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays.pop("meta")).decode())
    meta["roughgas_version"] = "0.0.1"
    np.savez(a / "checkpoint.npz", meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)
    rc, _, err = cli(["resume", str(a)], capsys)
    assert rc == 2 and "another version" in err
    # corrupt bytes
    (a / "checkpoint.npz").write_bytes(good[: len(good) // 3])
    rc, _, err = cli(["resume", str(a)], capsys)
    assert rc == 2 and "corrupt" in err
    # nothing earlier is lost: the scene file is still there, no half-written output
    assert (a / "scene.toml").exists() and not (a / "energies.csv").exists()
    rc, _, err = cli(["resume", str(tmp_path / "nothing-here")], capsys)
    assert rc == 2 and "no checkpoint" in err


def test_ensemble_is_the_same_for_any_number_of_processes(tmp_path, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    assert cli(["run", "--out", str(one), "--quiet", "--seeds", "1-3", "--jobs", "1", *SMALL]) == 0
    assert cli(["run", "--out", str(two), "--quiet", "--seeds", "1-3", "--jobs", "2", *SMALL]) == 0
    table = pd.read_csv(two / "ensemble.csv")
    assert list(table.columns) == ["t", "tau", "T_mean", "T_sem", "R_mean", "R_sem",
                                   "collisions_per_particle_mean", "seeds"]
    assert table["seeds"].iloc[0] == 3
    for k in (1, 2, 3):
        assert (one / f"seed-{k}" / "energies.csv").read_bytes() == \
            (two / f"seed-{k}" / "energies.csv").read_bytes()
    assert (one / "ensemble.csv").read_bytes() == (two / "ensemble.csv").read_bytes()
    # the ensemble mean is the mean of the seeds
    T = [pd.read_csv(one / f"seed-{k}" / "energies.csv")["T"].iloc[5] for k in (1, 2, 3)]
    assert abs(table["T_mean"].iloc[5] - np.mean(T)) <= 1e-15


def test_sweep_runs_a_grid_skips_finished_points_and_writes_one_table(tmp_path, capsys):
    root = Path(__file__).resolve().parents[1]
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'scene = "{root / "scenes" / "2d_small.toml"}"\nseeds = "1-2"\n'
                     '[grid]\ntangential_restitution = [-1.0, 0.5]\nrestitution = [0.99, 0.6]\n'
                     '[set]\n"stop.temperature" = 0.1\n')
    out = tmp_path / "out"
    assert cli(["sweep", str(sweep), "--out", str(out), "--quiet", "--jobs", "2"]) == 0
    table = pd.read_csv(out / "results.csv")
    assert list(table.columns[:3]) == ["tangential_restitution", "restitution", "seed"]
    assert len(table.groupby(["tangential_restitution", "restitution", "seed"])) == 8
    done = out / "tangential_restitution=0.5,restitution=0.6" / "seed-2" / "energies.csv"
    stamp = done.stat().st_mtime_ns
    assert cli(["sweep", str(sweep), "--out", str(out), "--quiet"]) == 0  # all finished: skipped
    assert done.stat().st_mtime_ns == stamp
    smooth = table[(table.tangential_restitution == -1.0)]
    assert (smooth["R"] == 0).all()


def test_sweep_with_any_executor(tmp_path):
    """The executor is pluggable: a thread pool here stands in for a dask client's."""
    from concurrent.futures import ThreadPoolExecutor
    from roughgas.ensemble import load_sweep, run_sweep
    root = Path(__file__).resolve().parents[1]
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'scene = "{root / "scenes" / "2d_small.toml"}"\nseeds = "3"\n'
                     '[grid]\nrestitution = [0.9]\n[set]\n"stop.temperature" = 0.2\n')
    with ThreadPoolExecutor(2) as ex:
        table = run_sweep(load_sweep(sweep), tmp_path / "o", executor=ex)
    assert set(table["seed"]) == {3}


def test_unwritable_output_and_bad_sweep_are_one_line_errors(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    rc, _, err = cli(["run", "--out", str(f / "sub"), *SMALL], capsys)
    assert rc == 2 and "cannot write" in err and len(err.strip().splitlines()) == 1
    rc, _, err = cli(["run", "--out", str(f), *SMALL], capsys)
    assert rc == 2 and "is a file" in err
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "nope.toml"\n[grid]\nrestitution = 0.5\n')
    rc, _, err = cli(["sweep", str(bad)], capsys)
    assert rc == 2 and "restitution" in err
    rc, _, err = cli(["run", "--seeds", "5-1", *SMALL, "--out", str(tmp_path / "s")], capsys)
    assert rc == 2 and "--seeds" in err


def test_progress_line_on_a_terminal_only(tmp_path):
    rc, seen = stderr_on_a_terminal([sys.executable, "-m", "roughgas", "run", "--out",
                                     str(tmp_path / "p"), "--set", "particles=3000",
                                     "--set", "stop.temperature=1e-4"])
    assert rc == 0
    assert "collisions/s" in seen and "left" in seen
    q = subprocess.run([sys.executable, "-m", "roughgas", "run", "--out", str(tmp_path / "q"),
                        *SMALL], capture_output=True, text=True)
    assert q.returncode == 0 and "collisions/s" not in q.stderr
