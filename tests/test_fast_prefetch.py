"""The fast engine's large-N code paths (issue 17): from PREFETCH_N particles on, the event
loop prefetches the first particle of each scanned cell, the tree paths of an event, the
records of the tree's runner-up and what the runner-up's event reads first.  A prefetch only
changes when memory is read, never a value: a variant compiled with PREFETCH_N = 0 (every path
taken at a small N) carries out the same events, bit for bit, as the default one (which takes
none of them there), through collisions, crossings and re-predictions alike, in 2D and 3D."""
import math

import numpy as np
import pytest

from roughgas.core.jit import load_variant
from roughgas.core.scene import scene_from_dict
from roughgas.fast import FastEngine
from roughgas.fast import kernels as K

DEFAULT_LINE = "PREFETCH_N = 32768\n"


def prefetching_kernels(engine):
    """The engine's variant with every large-N prefetch path switched on."""
    key = (engine.D, engine.effects.rotation, engine.effects.contact_time_model, engine.allpairs,
           engine.law.name)
    text = K.variant_source(*key)
    assert text.count(DEFAULT_LINE) == 1, "the template's PREFETCH_N line changed"
    text = text.replace(DEFAULT_LINE, "PREFETCH_N = 0\n")
    tag = (f"{engine.D}d_" + "".join("1" if v else "0" for v in key[1:4]) +
           f"_{engine.law.name}_prefetch_all")
    mod = load_variant(text, "roughgas.fast._variant", tag)
    return K.Kernels(run_events=mod.run_events, predict_all=mod.predict_all)


@pytest.mark.parametrize("dim", [2, 3])
def test_prefetch_paths_change_no_event(dim):
    sc = scene_from_dict(dict(dimension=dim, particles=400, volume_fraction=0.1, restitution=0.9,
                              tangential_restitution=-1.0, seed=5, equilibration=2,
                              stop={"temperature": 1e-300, "time": 1e300}))
    a = FastEngine(sc, log_capacity=4000)
    b = FastEngine(sc, log_capacity=4000)
    assert a.N < 32768 and not a.allpairs
    b.kern = prefetching_kernels(b)
    for e in (a, b):
        e.start()
        e.advance(math.inf, 4000)
    c = a.counters()
    assert c["cell_crossings"] > 1000 and c["partner_rescans"] > 50  # every kind of event ran
    assert a.event_log() == b.event_log()
    for name in ("rec", "ints", "events", "tt", "tw", "head", "counters"):
        np.testing.assert_array_equal(getattr(a.state, name), getattr(b.state, name), err_msg=name)
    assert a.time == b.time
