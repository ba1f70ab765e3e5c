"""The fast engine's event queue, the 4-ary tournament tree of fast/kernels.py, against a
brute-force minimum: after any sequence of leaf updates (ties of time, infinite times, pair and
crossing events mixed, both particles of a pair holding its one collision) the root holds the
earliest event in the reference's order (time, then the key (lower index, higher index, kind),
then the particle), and every node equals what a rebuild from scratch gives."""
import math

import numpy as np
import pytest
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


def new_tree(N):
    S = K.tree_sizes(N)[2]
    return np.full(S, math.inf), np.zeros(S, np.int32)


@pytest.mark.parametrize("N", [1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 13, 64, 65, 97, 1000, 10976, 97556])
def test_layout(N):
    """Every internal node has 4 children, at most 2 padding leaves, the leaves last; every
    child group starts on a multiple of 4 (one cache line of times); parent and children agree."""
    M, I, S = K.tree_sizes(N)
    assert (M - 1) % (K.ARITY - 1) == 0 and 0 <= M - N <= K.ARITY - 2
    assert M == (K.ARITY - 1) * I + 1
    assert S == K.ARITY * (I + 1) and S - M == K.tree_leaf_base(N) == K.TREE_ROOT + I
    assert S <= 4 * N / 3 + 8
    for p in range(K.TREE_ROOT, K.TREE_ROOT + I):
        c = K.ARITY * (p - K.ARITY + 2)
        assert c % K.ARITY == 0 and c + K.ARITY <= S
        assert all((q >> K.LOG_ARITY) + K.ARITY - 2 == p for q in range(c, c + K.ARITY))


@settings(max_examples=200, deadline=None)
@given(N=st.integers(1, 70), data=st.data())
def test_root_is_the_earliest_event_after_any_updates(N, data):
    tpair = np.array(data.draw(st.lists(times, min_size=N, max_size=N)))
    tcross = np.array(data.draw(st.lists(times, min_size=N, max_size=N)))
    ppair = np.array(data.draw(st.lists(st.integers(0, N - 1), min_size=N, max_size=N)),
                     np.int32)
    kpair = np.array(data.draw(st.lists(st.sampled_from([0, 2]), min_size=N, max_size=N)),
                     np.int8)
    # mutual pairs holding one event (equal keys: the lower particle must win)
    for i, j in data.draw(st.lists(st.tuples(st.integers(0, N - 1), st.integers(0, N - 1)),
                                   max_size=N // 2)):
        if i != j:
            ppair[i], ppair[j] = j, i
            tpair[j] = tpair[i]
            tcross[i] = tcross[j] = math.inf
            kpair[j] = kpair[i]
    tt, tw = new_tree(N)
    K.tree_build(tt, tw, tpair, ppair, kpair, tcross)
    updates = data.draw(st.lists(st.tuples(st.integers(0, N - 1), times, times,
                                           st.integers(0, N - 1), st.sampled_from([0, 2]),
                                           st.booleans()), max_size=40))
    r = K.TREE_ROOT
    for step in range(len(updates) + 1):
        best = brute_force_winner(tpair, ppair, kpair, tcross)
        if best is None:
            assert tt[r] == math.inf
        else:
            assert (tt[r], tw[r]) == (best[0], best[2])
        # every node as a rebuild gives it (the particle where the time is finite)
        tt2, tw2 = new_tree(N)
        K.tree_build(tt2, tw2, tpair, ppair, kpair, tcross)
        finite = tt2[r:] < math.inf
        np.testing.assert_array_equal(tt[r:], tt2[r:])
        np.testing.assert_array_equal(tw[r:][finite], tw2[r:][finite])
        if step == len(updates):
            break
        i, tp, tc, p, kind, mutual = updates[step]
        tpair[i], tcross[i], ppair[i], kpair[i] = tp, tc, p, kind
        if mutual and p != i:  # both particles of a pair get one event, updated in turn
            tpair[p], tcross[p], ppair[p], kpair[p] = tp, math.inf, i, kind
            tcross[i] = math.inf
            K.tree_update(i, tt, tw, tpair, ppair, kpair, tcross)
            K.tree_update(p, tt, tw, tpair, ppair, kpair, tcross)
            continue
        K.tree_update(i, tt, tw, tpair, ppair, kpair, tcross)


@pytest.mark.parametrize("N", [1, 2, 3, 5, 7, 64, 97, 1000, 10976])
def test_long_random_sequences(N):
    """Many updates as the event loop makes them (mostly the root's particle, to a later time;
    a few exact ties and infinities): the root is the brute-force minimum at every step."""
    rng = np.random.default_rng(N)
    tpair = rng.random(N) * 10
    tcross = rng.random(N) * 10
    tpair[rng.random(N) < 0.1] = math.inf
    ppair = rng.integers(0, N, N).astype(np.int32)
    kpair = np.zeros(N, np.int8)
    tt, tw = new_tree(N)
    K.tree_build(tt, tw, tpair, ppair, kpair, tcross)
    r = K.TREE_ROOT
    for _ in range(2000):
        t = np.minimum(tpair, tcross)
        tmin = t.min()
        assert tt[r] == tmin
        if tmin < math.inf:
            tied = np.flatnonzero(t == tmin)
            best = min((K.event_key(w, tpair, ppair, kpair, tcross, N), w) for w in tied)[1]
            assert tw[r] == best
        i = int(tw[r]) if rng.random() < 0.7 else int(rng.integers(N))
        u = rng.random()
        now = tt[r] if tt[r] < math.inf else 0.0
        tpair[i] = now if u < 0.05 else (math.inf if u < 0.1 else now + rng.random() * 10)
        tcross[i] = now + rng.random() * 10
        ppair[i] = rng.integers(N)
        K.tree_update(i, tt, tw, tpair, ppair, kpair, tcross)
