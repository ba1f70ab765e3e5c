"""The fast engine's event queue, the tournament tree of fast/kernels.py, against a brute-force
minimum: after any sequence of leaf updates (ties of time, infinite times, pair and crossing
events mixed) the root holds the earliest event in the reference's order (time, then the key
(lower index, higher index, kind), then the particle), and every node equals what a rebuild
from scratch gives."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from roughgas.fast import kernels as K

# few distinct times, so that ties of time (and of infinity) are common
times = st.sampled_from([0.0, 0.5, 1.0, 1.0, 2.0, math.inf])


def brute_force_winner(tpair, ppair, kpair, tcross):
    N = tpair.shape[0]
    best = None
    for w in range(N):
        t = min(tpair[w], tcross[w])
        key = K.event_key(w, tpair, ppair, kpair, tcross, N)
        cand = (t, key, w)
        if t < math.inf and (best is None or cand < best):
            best = cand
    return best


@settings(max_examples=60, deadline=None)
@given(N=st.integers(1, 40), data=st.data())
def test_root_is_the_earliest_event_after_any_updates(N, data):
    tpair = np.array(data.draw(st.lists(times, min_size=N, max_size=N)))
    tcross = np.array(data.draw(st.lists(times, min_size=N, max_size=N)))
    ppair = np.array(data.draw(st.lists(st.integers(0, N - 1), min_size=N, max_size=N)),
                     np.int32)
    kpair = np.zeros(N, np.int8)
    tt = np.full(2 * N, math.inf)
    tw = np.zeros(2 * N, np.int32)
    K.tree_build(tt, tw, tpair, ppair, kpair, tcross)
    updates = data.draw(st.lists(st.tuples(st.integers(0, N - 1), times, times,
                                           st.integers(0, N - 1)), max_size=30))
    for step in range(len(updates) + 1):
        best = brute_force_winner(tpair, ppair, kpair, tcross)
        if best is None:
            assert tt[1] == math.inf  # the root (for N = 1 the one leaf)
        else:
            assert (tt[1], tw[1]) == (best[0], best[2])
        # every node as a rebuild gives it
        tt2 = np.full(2 * N, math.inf)
        tw2 = np.zeros(2 * N, np.int32)
        K.tree_build(tt2, tw2, tpair, ppair, kpair, tcross)
        finite = tt2[1:] < math.inf
        np.testing.assert_array_equal(tt[1:], tt2[1:])
        np.testing.assert_array_equal(tw[1:][finite], tw2[1:][finite])
        if step == len(updates):
            break
        i, tp, tc, p = updates[step]
        tpair[i], tcross[i], ppair[i] = tp, tc, p
        K.tree_update(i, tt, tw, tpair, ppair, kpair, tcross)
