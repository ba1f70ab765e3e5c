"""Issue 12: no silent wrong results.  Each test runs as a user would (the CLI, in a temporary
folder) and asserts the exit code, the single line on stderr, and that nothing is left behind or
that a stale result was not reused."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import stderr_on_a_terminal
from roughgas.cli import build_parser, estimated_collisions_per_particle, main
from roughgas.core.scene import load_scene, scene_from_dict
from roughgas.engines import ENGINES
from roughgas.runner import Runner

ROOT = Path(__file__).resolve().parents[1]
# tiny and quick: the reference engine, 50 disks, cooled to T = 0.5
TINY = ["--engine", "reference", "--set", "particles=50", "--set", "stop.temperature=0.5"]
COLLAPSE = ["--set", "particles=150", "--set", "volume_fraction=0.5", "--set", "restitution=0.2",
            "--set", "tangential_restitution=-1", "--set", "stop.temperature=1e-6"]


def cli(args, capsys):
    try:
        rc = main(args)
    except SystemExit as e:  # argparse
        rc = e.code
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("roughgas: error: "), err
    return lines[0]


def files(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.stat().st_mtime_ns
            for p in folder.rglob("*") if p.is_file()}


# ---- stale reuse ------------------------------------------------------------------------------
def test_ensemble_reuses_only_matching_runs(tmp_path, capsys):
    out = tmp_path / "ens"
    base = ["run", "--seeds", "1-2", "--jobs", "1", "--out", str(out), "--quiet", *TINY]
    assert cli(base, capsys)[0] == 0
    before = files(out)
    # the same command again: everything reused, nothing rewritten but ensemble.csv
    assert cli(base, capsys)[0] == 0
    after = files(out)
    assert {k: v for k, v in after.items() if k != "ensemble.csv"} == \
        {k: v for k, v in before.items() if k != "ensemble.csv"}
    # another restitution, without --force: refused in one line naming the field; nothing touched
    rc, _, err = cli(base + ["--set", "restitution=0.5"], capsys)
    line = one_error_line(err)
    assert rc == 2 and "seed-1: stored run differs in restitution (0.99 stored, 0.5 asked)" in line
    assert "use --force to rerun" in line
    assert files(out) == after
    # with --force: rerun (the case: it printed r = 0.5 and kept the r = 0.99 results)
    assert cli(base + ["--force", "--set", "restitution=0.5"], capsys)[0] == 0
    for s in (1, 2):
        meta = json.loads((out / f"seed-{s}" / "run.json").read_text())
        assert meta["scene"]["restitution"] == 0.5
        assert load_scene(out / f"seed-{s}" / "scene.toml").restitution == 0.5
    # a run of another code version is not reused either
    meta_path = out / "seed-2" / "run.json"
    meta = json.loads(meta_path.read_text())
    meta["code_fingerprint"] = "0" * 64
    meta_path.write_text(json.dumps(meta))
    rc, _, err = cli(base + ["--set", "restitution=0.5"], capsys)
    assert rc == 2 and "seed-2: stored run differs in code_fingerprint" in one_error_line(err)


def test_sweep_reruns_a_changed_fixed_field_only_with_force(tmp_path, capsys):
    sweep = tmp_path / "sweep.toml"
    text = (f'scene = "{ROOT / "scenes" / "2d_small.toml"}"\nseeds = "1"\nengine = "reference"\n'
            '[grid]\nrestitution = [0.9, 0.8]\n[set]\nparticles = 50\n"stop.temperature" = {T}\n')
    sweep.write_text(text.format(T="0.5"))
    out = tmp_path / "out"
    assert cli(["sweep", str(sweep), "--out", str(out), "--quiet", "--jobs", "1"], capsys)[0] == 0
    first = pd.read_csv(out / "results.csv")
    stamp = files(out)
    # the case: stop.temperature changed, and the old runs were reported in 5 s
    sweep.write_text(text.format(T="0.3"))
    rc, _, err = cli(["sweep", str(sweep), "--out", str(out), "--jobs", "1"], capsys)
    line = one_error_line(err)
    assert rc == 2 and "stop.temperature (0.5 stored, 0.3 asked)" in line and "--force" in line
    assert files(out) == stamp
    assert cli(["sweep", str(sweep), "--out", str(out), "--quiet", "--jobs", "1", "--force"],
               capsys)[0] == 0
    second = pd.read_csv(out / "results.csv")
    assert second.groupby("restitution")["T"].min().max() <= 0.3 < first["T"].min()


def test_a_checkpoint_of_another_scene_is_not_resumed(tmp_path, capsys, monkeypatch):
    out = tmp_path / "ens"
    base = ["run", "--seeds", "1", "--jobs", "1", "--out", str(out), "--quiet", *TINY]
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "50")
    rc, _, err = cli(base, capsys)
    assert rc == 130 and "interrupted" in err and len(err.strip().splitlines()) == 1
    assert (out / "seed-1" / "checkpoint.npz").exists()
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    rc, _, err = cli(base + ["--set", "tangential_restitution=0.5"], capsys)
    assert rc == 2 and "stored checkpoint differs in tangential_restitution (0 stored, 0.5 asked)" \
        in one_error_line(err)
    assert (out / "seed-1" / "checkpoint.npz").exists()
    # the same scene resumes it; the result equals an uninterrupted run, bit for bit
    assert cli(base, capsys)[0] == 0
    assert json.loads((out / "seed-1" / "run.json").read_text())["resumed"] is True
    ref = tmp_path / "ref"
    assert cli(["run", "--seeds", "1", "--jobs", "1", "--out", str(ref), "--quiet", *TINY],
               capsys)[0] == 0
    assert (out / "seed-1" / "energies.csv").read_bytes() == (ref / "seed-1" / "energies.csv").read_bytes()


def test_force_on_a_single_run_deletes_the_stale_results_first(tmp_path, capsys, monkeypatch):
    out = tmp_path / "one"
    assert cli(["run", "--out", str(out), "--quiet", *TINY], capsys)[0] == 0
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "20")
    rc, _, _ = cli(["run", "--out", str(out), "--force", "--quiet", *TINY,
                    "--set", "restitution=0.5"], capsys)
    assert rc == 130
    # only the new run's scene and checkpoint: no energies.csv of r = 0.99 next to them
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz", "scene.toml"]
    assert load_scene(out / "scene.toml").restitution == 0.5


# ---- derived defaults -------------------------------------------------------------------------
def test_inertia_is_derived_from_the_dimension_wherever_the_scene_is_built(tmp_path, capsys):
    sc = load_scene(ROOT / "scenes" / "2d_small.toml")
    assert sc.q == 0.5 and sc.replace(dimension=3).q == 0.4
    assert sc.replace(dimension=3).replace(dimension=2).q == 0.5
    explicit = sc.replace(dimension=3, inertia=0.5)
    assert explicit.q == 0.5 and explicit.replace(dimension=2).q == 0.5
    assert "inertia" not in sc.to_dict() and sc.to_dict(resolved=True)["inertia"] == 0.5
    assert explicit.to_dict()["inertia"] == 0.5
    # equality is the physics: a given 0.5 in 2D equals the derived one
    assert sc == sc.replace(inertia=0.5)
    # scene.toml round trip keeps a derived default derived
    p = tmp_path / "s.toml"
    p.write_text(sc.to_toml())
    assert load_scene(p) == sc and load_scene(p).replace(dimension=3).q == 0.4
    # the anchors (explicit inertia) still load to the same scene
    for name in ("anchor_3d_rough", "anchor_3d_smooth", "anchor_2d_rough_tc"):
        a = load_scene(ROOT / "tests" / "data" / f"{name}.toml")
        assert a.derived_fields == () and a == scene_from_dict(a.to_dict())
    # a sweep over the dimension from a 2D scene, run as a user would
    sweep = tmp_path / "dim.toml"
    sweep.write_text(f'scene = "{ROOT / "scenes" / "2d_small.toml"}"\nseeds = "1"\n'
                     'engine = "reference"\n[grid]\ndimension = [2, 3]\n'
                     '[set]\nparticles = 30\nvolume_fraction = 0.1\n"stop.collisions_per_particle" = 0.5\n')
    out = tmp_path / "o"
    assert cli(["sweep", str(sweep), "--out", str(out), "--quiet", "--jobs", "1"], capsys)[0] == 0
    assert load_scene(out / "dimension=3" / "seed-1" / "scene.toml").q == 0.4
    assert load_scene(out / "dimension=2" / "seed-1" / "scene.toml").q == 0.5


# ---- sweep fields -----------------------------------------------------------------------------
@pytest.mark.parametrize("line,needle", [
    ('engine = "gpu"', "'engine' = 'gpu': must be one of " + ", ".join(ENGINES)),
    ("seeds = 3", 'write "1-3" (seeds 1 to 3) or "3" (seed 3 only)'),
    ("colour = 1", "unknown sweep field 'colour'"),
])
def test_bad_sweep_fields_are_refused(line, needle, tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'scene = "{ROOT / "scenes" / "2d_small.toml"}"\n{line}\n[grid]\nrestitution = [0.9]\n')
    rc, _, err = cli(["sweep", str(sweep), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and needle in one_error_line(err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("text,needle", [
    ('scene = 5\n[grid]\nrestitution = [0.9]\n', "'scene' = 5: must be the path"),
    ('scene = "{s}"\n[grid]\nrestitution = [0.9, 0.9]\n', "repeats the value 0.9"),
    ('scene = "{s}"\n[grid]\nrestitution = [0.9, 0.90]\n', "repeats the value 0.9"),
    ('scene = "{s}"\nseeds = "4-2"\n[grid]\nrestitution = [0.9]\n', "goes down"),
])
def test_bad_sweep_values_are_refused(text, needle, tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(text.replace("{s}", str(ROOT / "scenes" / "2d_small.toml")))
    rc, _, err = cli(["sweep", str(sweep), "--out", str(tmp_path / "o")], capsys)
    assert rc == 2 and needle in one_error_line(err)
    assert not (tmp_path / "o").exists()


# ---- a collapse keeps its samples, also in an ensemble ----------------------------------------
def test_collapse_in_an_ensemble_is_one_line_and_keeps_the_samples(tmp_path, capsys):
    out = tmp_path / "c"
    rc, _, err = cli(["run", "--seeds", "1-2", "--jobs", "1", "--out", str(out), "--quiet",
                      *COLLAPSE], capsys)
    lines = err.strip().splitlines()
    assert rc == 3 and len(lines) == 1 and "inelastic collapse in 2 of 2 runs (seed-1, seed-2)" in lines[0]
    for s in (1, 2):
        meta = json.loads((out / f"seed-{s}" / "run.json").read_text())
        assert meta["stopped_by"] == "inelastic_collapse"
        assert len(pd.read_csv(out / f"seed-{s}" / "energies.csv")) >= 1


# ---- one line, exit 2, nothing created --------------------------------------------------------
def _bad_inputs(tmp):
    latin1 = tmp / "latin1.toml"
    latin1.write_bytes("# caf\xe9\ndimension = 2\n".encode("latin-1"))
    sweep5 = tmp / "sweep5.toml"
    sweep5.write_text("scene = 5\n[grid]\nrestitution = [0.9]\n")
    a_file = tmp / "a_file"
    a_file.write_text("x")
    o = str(tmp / "o")
    return [
        (["run", str(latin1), "--out", o], "not UTF-8"),
        (["scene", str(latin1)], "not UTF-8"),
        (["run", "--seeds", "1-2", "--jobs", "-3", "--out", o], "--jobs"),
        (["run", "--seeds", "1-2", "--jobs", "0", "--out", o], "--jobs"),
        (["run", "--seeds", "5-1", "--out", o], "write 1-5"),
        (["run", "--seeds", "1-100000000", "--out", o], "at most 10000"),
        (["run", "--checkpoint-every", "-1", "--out", o], "--checkpoint-every"),
        (["run", "--checkpoint-every", "nan", "--out", o], "--checkpoint-every"),
        (["run", "--checkpoint-every", "inf", "--out", o], "--checkpoint-every"),
        (["sweep", str(sweep5), "--out", o], "'scene' = 5"),
        (["sweep", str(sweep5), "--out", o, "--jobs", "0"], "--jobs"),
        (["report", "--out", str(a_file), "--scale", "smoke"], "is a file"),
        (["theory", "--dim", "2", "--r", "0.9", "--beta", "0", "--tau-max", "1e300"], "at most 1e+08"),
        (["theory", "--dim", "2", "--r", "0.9", "--beta", "0", "--tau-max", "10", "--points", "1e8"],
         "--points must be from 2 to 1000000"),
        (["theory", "--dim", "2", "--r", "0.9", "--beta", "0", "--tau-max", "10", "--points", "x"],
         "--points"),
        (["bench", "--collisions", "0"], "--collisions must be at least 1"),
        (["bench", "--dim", "2", "--collisions", "0"], "--collisions must be at least 1"),
    ]


def test_bad_inputs_are_one_line_with_exit_code_2_and_create_nothing(tmp_path, capsys):
    for args, needle in _bad_inputs(tmp_path):
        before = sorted(p.name for p in tmp_path.iterdir())
        rc, out, err = cli(args, capsys)
        assert rc == 2, (args, err)
        assert needle in one_error_line(err), (args, err)
        assert out == "", args
        assert sorted(p.name for p in tmp_path.iterdir()) == before, args


def test_a_truncated_checkpoint_array_is_one_line(tmp_path, capsys, monkeypatch):
    a = tmp_path / "a"
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "50")
    assert cli(["run", "--out", str(a), "--quiet", *TINY], capsys)[0] == 130
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    with np.load(a / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files}
    name = max((k for k in arrays if k != "meta" and arrays[k].ndim >= 1), key=lambda k: arrays[k].size)
    arrays[name] = arrays[name][: len(arrays[name]) // 2]
    np.savez(a / "checkpoint.npz", **arrays)
    rc, _, err = cli(["resume", str(a)], capsys)
    assert rc == 2 and "checkpoint" in one_error_line(err)
    assert not (a / "energies.csv").exists()


def test_an_output_folder_that_becomes_unwritable_keeps_the_last_checkpoint(tmp_path, capsys, monkeypatch):
    """Tests run as root, where a read-only folder is still written: instead, after the first
    periodic checkpoint the temporary checkpoint path becomes a folder, so that the next
    checkpoint cannot be written (IsADirectoryError), as on a full or vanished disk."""
    out = tmp_path / "w"
    original = Runner._checkpoint

    def checkpoint_then_break(self, *a, **k):
        path = original(self, *a, **k)
        (self.out / ".checkpoint.npz.tmp").mkdir(exist_ok=True)
        return path

    monkeypatch.setattr(Runner, "_checkpoint", checkpoint_then_break)
    rc, _, err = cli(["run", "--out", str(out), "--quiet", "--checkpoint-every", "0.5", *TINY], capsys)
    line = one_error_line(err)
    assert rc == 2 and "cannot write the checkpoint" in line
    assert f"the last checkpoint is {out / 'checkpoint.npz'}" in line and "roughgas resume" in line
    assert not (out / "energies.csv").exists()
    monkeypatch.undo()
    (out / ".checkpoint.npz.tmp").rmdir()
    assert cli(["resume", str(out), "--quiet"], capsys)[0] == 0
    ref = tmp_path / "ref"
    assert cli(["run", "--out", str(ref), "--quiet", *TINY], capsys)[0] == 0
    assert (out / "energies.csv").read_bytes() == (ref / "energies.csv").read_bytes()


# ---- unreachable stops ------------------------------------------------------------------------
def test_an_unreachable_temperature_stop_is_warned_once(tmp_path, capsys):
    rc, _, err = cli(["run", "--out", str(tmp_path / "e"), "--quiet", *TINY,
                      "--set", "restitution=1", "--set", "tangential_restitution=-1",
                      "--set", "stop.collisions_per_particle=2"], capsys)
    lines = err.strip().splitlines()
    assert rc == 0 and len(lines) == 1
    assert lines[0].startswith("roughgas: warning: stop.temperature = 0.5 is never reached")
    assert json.loads((tmp_path / "e" / "run.json").read_text())["stopped_by"] == "collisions_per_particle"
    # perfectly rough and elastic: T_tr falls to the equipartition value D/(3D-3), not below
    rc, _, err = cli(["run", "--out", str(tmp_path / "r"), "--quiet", *TINY,
                      "--set", "restitution=1", "--set", "tangential_restitution=1",
                      "--set", "stop.temperature=0.9", "--set", "stop.collisions_per_particle=2"], capsys)
    assert rc == 0 and err == ""  # 0.9 > 2/3 is reachable
    rc, _, err = cli(["run", "--out", str(tmp_path / "d"), "--quiet", *TINY], capsys)
    assert rc == 0 and err == ""


# ---- Ctrl-C stops the whole job ---------------------------------------------------------------
def test_a_ctrl_c_where_python_would_swallow_it_is_sent_again():
    """Where an exception from the Ctrl-C handler would be swallowed and printed as "Exception
    ignored" (in a __del__, as llvmlite's freeing of compiled code, and in whatever it calls;
    in llvmlite's callbacks), the runner sends the signal again instead of raising."""
    from roughgas.runner import _would_be_swallowed
    seen = {}

    def deep(depth):
        if depth:
            return deep(depth - 1)
        return _would_be_swallowed(sys._getframe())

    class Probe:
        def __del__(self):
            seen["in __del__"] = _would_be_swallowed(sys._getframe())
            seen["three calls below it"] = deep(3)

    Probe()  # freed at once
    assert seen == {"in __del__": True, "three calls below it": True}
    assert not _would_be_swallowed(sys._getframe())
    assert not deep(3)


def test_ctrl_c_stops_an_ensemble_and_the_same_command_finishes_it(tmp_path):
    out = tmp_path / "ens"
    cmd = [sys.executable, "-m", "roughgas", "run", "--seeds", "1-6", "--jobs", "2", "--out", str(out),
           "--quiet", "--checkpoint-every", "200", "--set", "particles=2000", "--set", "stop.temperature=1e-6",
           "--set", "stop.collisions_per_particle=1000"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    t0 = time.time()
    # a periodic checkpoint: a worker is in its event loop (a Ctrl-C while a worker compiles
    # or equilibrates is answered at once, with nothing to resume)
    while not any((out / f"seed-{s}" / "checkpoint.npz").exists() for s in (1, 2)):
        assert p.poll() is None, p.communicate()
        assert time.time() - t0 < 60
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)  # as a terminal does: the parent and its workers
    t1 = time.time()
    _, err = p.communicate(timeout=30)
    answered = time.time() - t1
    assert p.returncode == 130, err
    assert answered < 5.0, answered
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and "rerun the same command" in lines[0], err
    # no pending seed was started after the interrupt
    started = [s for s in range(1, 7) if (out / f"seed-{s}").exists()]
    assert len(started) <= 3, started
    checkpointed = [s for s in started if (out / f"seed-{s}" / "checkpoint.npz").exists()]
    finished = {s: (out / f"seed-{s}" / "energies.csv").stat().st_mtime_ns for s in started
                if (out / f"seed-{s}" / "energies.csv").exists()}
    assert checkpointed, err
    q = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert q.returncode == 0, q.stderr
    for s, stamp in finished.items():  # finished seeds kept
        assert (out / f"seed-{s}" / "energies.csv").stat().st_mtime_ns == stamp
    for s in checkpointed:  # checkpointed seeds resumed
        assert json.loads((out / f"seed-{s}" / "run.json").read_text())["resumed"] is True
        assert not (out / f"seed-{s}" / "checkpoint.npz").exists()
    assert len(pd.read_csv(out / "ensemble.csv")) > 5


def test_a_script_without_a_main_guard_is_refused_before_any_process_starts(tmp_path):
    script = tmp_path / "ens.py"
    script.write_text("import roughgas\n"
                      "sc = roughgas.load_scene(particles=50, stop={'temperature': 0.5})\n"
                      f"roughgas.run_ensemble(sc, [1, 2], {str(tmp_path / 'o')!r}, jobs=2)\n")
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    assert "if __name__ == \"__main__\":" in r.stderr and "jobs=1" in r.stderr
    assert not (tmp_path / "o").exists()
    guarded = tmp_path / "guarded.py"
    guarded.write_text("from roughgas.ensemble import _check_main_guard\n"
                       "def go():\n    _check_main_guard('x')\n"
                       "if __name__ == '__main__':\n    go()\n    print('ok')\n")
    r = subprocess.run([sys.executable, str(guarded)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


# ---- smaller things ---------------------------------------------------------------------------
def test_outputs_respect_the_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert cli(["run", "--out", str(tmp_path / "u"), "--quiet", *TINY], capsys)[0] == 0
    finally:
        os.umask(old)
    for name in ("energies.csv", "run.json", "scene.toml"):
        assert (tmp_path / "u" / name).stat().st_mode & 0o777 == 0o644, name


def test_version_and_help_for_every_option(capsys):
    rc, out, _ = cli(["--version"], capsys)
    assert rc == 0 and out.startswith("roughgas ")
    parser = build_parser()
    missing = []

    def walk(p, where):
        for a in p._actions:
            if a.__class__.__name__ == "_SubParsersAction":
                for name, sub in a.choices.items():
                    walk(sub, f"{where} {name}")
            if not a.help:
                missing.append(f"{where}: {a.option_strings or a.dest}")
    walk(parser, "roughgas")
    assert missing == []


def test_scene_shows_the_theory_constants_and_the_cost(tmp_path, capsys):
    rc, out, _ = cli(["scene", str(ROOT / "roughgas" / "scenes" / "default.toml")], capsys)
    assert rc == 0
    for name in ("A = ", "B = ", "C = ", "K = ", "F = ", "alpha = ", "estimated cost: about"):
        assert name in out, name
    rc, out, err = cli(["scene", str(ROOT / "roughgas" / "scenes" / "default.toml"),
                        "--set", "tangential_restitution=-1"], capsys)
    assert rc == 0 and "K undefined (" in out
    # the estimate against a run: the stop is reached between the two last samples
    sc = load_scene(ROOT / "roughgas" / "scenes" / "default.toml")
    c, which = estimated_collisions_per_particle(sc)
    assert which == "temperature"
    assert cli(["run", "--engine", "reference", "--out", str(tmp_path / "d"), "--quiet"], capsys)[0] == 0
    df = pd.read_csv(tmp_path / "d" / "energies.csv")
    before, last = df["collisions_per_particle"].iloc[-2], df["collisions_per_particle"].iloc[-1]
    assert 0.9 * before <= c <= 1.1 * last, (before, c, last)


def test_progress_of_an_ensemble_on_a_terminal(tmp_path):
    rc, text = stderr_on_a_terminal([sys.executable, "-m", "roughgas", "run", "--seeds", "1-2",
                                     "--jobs", "1", "--out", str(tmp_path / "p"), *TINY])
    assert rc == 0
    assert "0 of 2 runs done" in text and "1 of 2 runs done" in text and "s left" in text
