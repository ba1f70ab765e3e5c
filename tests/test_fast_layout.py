"""The fast engine's packed state (issue 17): the per-particle arrays live in records (x, v,
the clock and the next particle of the cell side by side, 64-byte aligned), and the former
array names are views into them; a restored state that is not aligned is realigned and goes
on with the same events."""
import copy
import math

import numpy as np
import pytest

from roughgas.core.scene import scene_from_dict
from roughgas.fast import FastEngine


def scene(dim, N=120, rho=0.15, seed=3):
    return scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=0.9,
                                tangential_restitution=0.2, seed=seed, equilibration=2,
                                stop={"temperature": 1e-300, "time": 1e300}))


def misaligned_copy(a):
    """A copy of a whose data start 8 bytes past a 64-byte boundary."""
    buf = np.empty(a.nbytes + 128, np.uint8)
    off = (-buf.ctypes.data) % 64 + 8
    b = buf[off:off + a.nbytes].view(a.dtype)
    b[:] = a
    assert b.ctypes.data % 64 == 8
    return b


@pytest.mark.parametrize("dim", [2, 3])
def test_views_alias_the_records(dim):
    e = FastEngine(scene(dim))
    assert not e.allpairs
    e.start()
    e.advance(math.inf, 300)
    s = e.state
    assert s.rec.ctypes.data % 64 == 0
    for name in ("x", "v", "clock", "img", "cell", "partner", "prv", "tpair", "ev"):
        assert any(np.shares_memory(getattr(s, name), getattr(s, packed))
                   for packed in ("rec", "ints", "events")), name
    assert s.x.shape == s.v.shape == s.img.shape == (dim, e.N) and s.cell.shape == (3, e.N)
    # the stored positions are the snapshot's, advanced to a common time
    snap = e.snapshot()
    pos = np.mod(s.x + s.v * (e.time - s.clock), e.L)
    np.testing.assert_allclose(snap.positions, pos.T, atol=1e-9)
    # assigning through a view writes the record
    v0 = s.v.copy()
    s.v *= 2.0
    np.testing.assert_array_equal(s.rec.reshape(e.N, -1)[:, 3:3 + dim].T, 2.0 * v0)


@pytest.mark.parametrize("dim", [2, 3])
def test_a_misaligned_restored_state_continues_the_same_events(dim):
    sc = scene(dim, seed=11)
    a = FastEngine(sc, log_capacity=2000)
    a.start()
    a.advance(math.inf, 700)
    st = copy.deepcopy(a.state)
    for name in ("rec", "ints", "events", "tt", "tw"):
        setattr(st, name, misaligned_copy(getattr(st, name)))
    b = FastEngine(sc, log_capacity=2000)
    b.restore(st)
    for name in ("rec", "ints", "events", "tt", "tw"):
        assert getattr(b.state, name).ctypes.data % 64 == 0, name
    for e in (a, b):
        e.advance(math.inf, 2000)
    assert a.event_log()[700:] == b.event_log()[-1300:]
    np.testing.assert_array_equal(a.state.rec, b.state.rec)
    np.testing.assert_array_equal(a.state.events, b.state.events)
