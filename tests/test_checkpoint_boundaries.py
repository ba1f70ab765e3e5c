"""A checkpoint taken at an arbitrary chunk boundary continues the very same run: for both
engines, through the engine interface (state, restore of a deep copy into a fresh engine),
through the Runner (checkpoint_every, an interrupt after a random number of collisions,
load_checkpoint) and through the command line (`roughgas run --engine reference
--checkpoint-every C`, interrupted, then `roughgas resume`)."""
import copy
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughgas.cli import main
from roughgas.core.engine import state_to_arrays
from roughgas.core.scene import scene_from_dict
from roughgas.engines import engine_class
from roughgas.runner import Interrupted, Runner, load_checkpoint

END = 800  # collisions of every continued run


def scene(dim, tc, seed, **stop):
    return scene_from_dict(dict(dimension=dim, particles=40 if dim == 2 else 60,
                                volume_fraction=0.2 if dim == 2 else 0.1, restitution=0.8,
                                tangential_restitution=0.3, contact_time=tc, seed=seed,
                                equilibration=2, sampling={"first": 0.01, "per_decade": 20},
                                stop={"temperature": 1e-300, "time": 1e300, **stop}))


def assert_same_state(a, b):
    sa, sb = state_to_arrays(a.state), state_to_arrays(b.state)
    assert sa.keys() == sb.keys()
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)


@settings(max_examples=6, deadline=None)
@given(engine=st.sampled_from(["fast", "reference"]), dim=st.sampled_from([2, 3]),
       tc=st.sampled_from([0.0, 1e-3]), seed=st.integers(0, 2 ** 31), by_time=st.booleans(),
       cut=st.integers(0, END - 1), t_cut=st.floats(0.0, 2.0))
def test_restore_of_a_state_continues_the_same_events(engine, dim, tc, seed, by_time, cut, t_cut):
    sc = scene(dim, tc, seed)
    cls = engine_class(engine)
    a = cls(sc, log_capacity=END)
    a.start()
    if by_time:  # a boundary at a sample time: every event before t_cut done
        a.advance(t_cut, END)
    else:        # a boundary right after a collision
        a.advance(math.inf, cut)
    n0 = a.collisions
    b = cls(sc, log_capacity=END)
    b.restore(copy.deepcopy(a.state))
    assert (b.time, b.collisions) == (a.time, a.collisions)
    # both go on to the same end, with a sample time on the way
    t_mid = a.time + 0.5
    for eng in (a, b):
        eng.advance(t_mid, END)
    sa, sb = a.snapshot(), b.snapshot()
    assert sa.time == sb.time
    for eng in (a, b):
        eng.advance(math.inf, END)
    assert a.collisions == b.collisions == END
    assert a.time == b.time
    assert_same_state(a, b)
    # the collisions after the boundary, in the same order at the same times (the restored
    # engine logs those only: its log's last END - n0 entries)
    tail = END - n0
    la, lb = a.event_log(), b.event_log()
    assert len(la) == END and la[n0:] == lb[len(lb) - tail:]
    s1, s2 = a.snapshot(), b.snapshot()
    np.testing.assert_array_equal(s1.positions, s2.positions)
    np.testing.assert_array_equal(s1.velocities, s2.velocities)


def _interrupted_run(sc, engine, out, every, after):
    """A run interrupted after `after` collisions (as if Ctrl-C came then), with a checkpoint
    every `every` collisions per particle: returns the checkpoint's path."""
    old = os.environ.get("ROUGHGAS_INTERRUPT_AFTER")
    os.environ["ROUGHGAS_INTERRUPT_AFTER"] = str(after)
    try:
        with pytest.raises(Interrupted) as ex:
            Runner(sc, out, checkpoint_every=every, engine=engine).run()
    finally:
        if old is None:
            del os.environ["ROUGHGAS_INTERRUPT_AFTER"]
        else:
            os.environ["ROUGHGAS_INTERRUPT_AFTER"] = old
    return Path(ex.value.path)


@settings(max_examples=6, deadline=None)
@given(engine=st.sampled_from(["fast", "reference"]), dim=st.sampled_from([2, 3]),
       tc=st.sampled_from([0.0, 1e-3]), seed=st.integers(0, 2 ** 31),
       every=st.floats(0.5, 20.0), after=st.integers(1, 700))
def test_runner_resumed_from_a_checkpoint_writes_the_same_energies(engine, dim, tc, seed, every, after):
    sc = scene(dim, tc, seed, collisions_per_particle=2.0 * END / (40 if dim == 2 else 60))
    whole = Runner(sc, engine=engine).run()
    with tempfile.TemporaryDirectory() as d:
        out = Path(d)
        path = _interrupted_run(sc, engine, out, every, after)
        assert path == out / "checkpoint.npz"
        ck = load_checkpoint(out)
        assert ck["engine"] == engine and ck["scene"] == sc
        assert ck["arrays_collisions"] >= after
        resumed = Runner(ck["scene"], out, checkpoint_every=every, engine=ck["engine"]).run(ck)
    assert resumed.energies_csv() == whole.energies_csv()
    assert resumed.metadata["counters"] == whole.metadata["counters"]


def test_reference_run_interrupted_then_resumed_is_byte_identical(tmp_path, monkeypatch, capsys):
    small = ["--engine", "reference", "--quiet", "--set", "particles=60",
             "--set", "stop.temperature=0.05", "--set", "equilibration=5"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "--out", str(b), *small]) == 0
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "500")
    rc = main(["run", "--out", str(a), "--checkpoint-every", "2", *small])
    err = capsys.readouterr().err
    assert rc == 130 and "checkpoint" in err, err
    assert (a / "checkpoint.npz").exists() and not (a / "energies.csv").exists()
    assert load_checkpoint(a)["engine"] == "reference"
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    assert main(["resume", str(a), "--quiet"]) == 0
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()
    assert len((b / "energies.csv").read_text().splitlines()) > 10  # the run went on after 500
