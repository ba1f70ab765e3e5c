"""Property tests of the two pieces of bookkeeping every event relies on: the periodic folding
of the delayed update (roughgas.core.physics.advance) and the fast engine's linked cells (cell
coordinates, head/nxt/prv lists, image counters) after any sequence of events, against a
rebuild from the current positions (roughgas.fast.kernels.build_cells)."""
import math
from fractions import Fraction

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from roughgas.core import physics
from roughgas.core.scene import scene_from_dict
from roughgas.fast import FastEngine
from roughgas.fast import kernels as K

boxes = st.floats(1.5, 1e3)
finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def flights(draw):
    L = draw(boxes)
    x = draw(st.floats(0.0, L, exclude_max=True))
    v = draw(st.floats(-1e3, 1e3, **finite))
    dt = draw(st.floats(0.0, 1e6, **finite))
    return x, v, dt, L


def circular_distance(a, b, L):
    d = abs(a - b)
    return min(d, L - d)


@settings(max_examples=500)
@given(flights())
def test_folding_lands_in_the_box_at_x_plus_v_dt_modulo_L(case):
    x, v, dt, L = case
    y = physics.advance(x, v, dt, L)
    assert 0.0 <= y < L
    # the exact residue of the rounded x + v dt (the function's first operation) modulo L
    raw = x + v * dt
    exact = float(Fraction(raw) % Fraction(L))
    # L * floor(raw / L) is one rounding of a number of size |raw|: a few ulps of max(|raw|, L)
    assert circular_distance(y, exact, L) <= 4 * math.ulp(max(abs(raw), L)), (y, exact)


@settings(max_examples=300)
@given(flights())
def test_folding_is_exact_for_dt_zero_and_idempotent_in_the_box(case):
    x, v, dt, L = case
    assert physics.advance(x, v, 0.0, L) == x          # no motion, no rounding
    assert physics.advance(x, 0.0, dt, L) == x
    y = physics.advance(x, v, dt, L)
    assert physics.advance(y, v, 0.0, L) == y          # a folded point stays where it is
    assert physics.advance(y, 0.0, dt, L) == y


@given(L=boxes, k=st.integers(-10 ** 6, 10 ** 6), s=st.sampled_from([-1.0, 1.0]))
def test_folding_of_points_just_outside_the_box(L, k, s):
    """Round-off at the box edges: -tiny folds to a point in [0, L) (L - tiny, or 0.0 where
    that rounds to L), and whole numbers of box lengths fold to [0, L) as well."""
    tiny = math.ulp(L) * 0.25
    y = physics.advance(0.0, s, tiny, L)
    assert 0.0 <= y < L
    z = physics.advance(0.0, float(k) * L, 1.0, L)
    assert 0.0 <= z < L
    assert circular_distance(z, 0.0, L) <= 4 * math.ulp(max(abs(k) * L, L))


# ---- linked cells against a rebuild ------------------------------------------------------------
def positions_now(e):
    """(D, N) positions at the engine's time, unfolded (relative to the stored x) and folded."""
    s = e.state
    dt = e.time - s.clock
    raw = s.x + s.v * dt
    folded = np.array([[physics.advance(s.x[d, i], s.v[d, i], dt[i], e.L) for i in range(e.N)]
                       for d in range(e.D)])
    return raw, folded


def cell_lists(head, nxt, prv, N):
    """Particles per cell by walking the linked lists, checking prv against nxt on the way."""
    seen = np.zeros(N, int)
    members = {}
    for c in range(head.size):
        i, before = head[c], -1
        out = []
        while i >= 0:
            assert prv[i] == before, f"prv[{i}] = {prv[i]}, expected {before}"
            seen[i] += 1
            assert seen[i] == 1, f"particle {i} twice in the lists"
            out.append(int(i))
            before, i = i, nxt[i]
        if out:
            members[c] = set(out)
    assert (seen == 1).all(), f"particles in no list: {np.flatnonzero(seen == 0)}"
    return members


def flat_index(cell, D, nside):
    c = np.zeros(cell.shape[1], np.int64)
    for d in range(D - 1, -1, -1):
        c = c * nside + cell[d]
    return c


@settings(max_examples=8, deadline=None)
@given(dim=st.sampled_from([2, 3]), N=st.integers(40, 250), rho=st.floats(0.01, 0.3),
       r=st.sampled_from([1.0, 0.8]), beta=st.sampled_from([-1.0, 0.4]),
       collisions=st.integers(0, 3000), seed=st.integers(0, 2 ** 31))
def test_cells_after_random_events_equal_a_rebuild(dim, N, rho, r, beta, collisions, seed):
    sc = scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
                              tangential_restitution=beta, seed=seed, equilibration=2,
                              stop={"temperature": 1e-300, "time": 1e300}))
    e = FastEngine(sc)
    assume(not e.allpairs)
    e.start()
    e.advance(math.inf, collisions)
    s = e.state
    D, w, L, nside = e.D, e.w, e.L, e.nside
    # 1. the engine's lists are a partition consistent with its own cell coordinates
    members = cell_lists(s.head, s.nxt, s.prv, N)
    own = flat_index(s.cell, D, nside)
    for c, ps in members.items():
        assert all(own[i] == c for i in ps)
    assert np.all((0 <= s.cell[:D]) & (s.cell[:D] < nside)) and np.all(s.cell[D:] == 0)
    # 2. image counters: in the frame of the stored x, cell d spans
    #    [cell w + img L, (cell + 1) w + img L] at the engine's time, to round-off
    raw, folded = positions_now(e)
    eps = 1e-9
    lo = s.cell[:D] * w + s.img * L
    assert np.all(raw >= lo - eps) and np.all(raw <= lo + w + eps), \
        np.max(np.maximum(lo - raw, raw - lo - w))
    # 3. a rebuild from the folded positions: the same cell for every particle that is not
    #    within round-off of a cell face (those may sit on either side), so the same set of
    #    particles per cell; image counters 0 after a rebuild
    cell2 = np.zeros_like(s.cell)
    head2 = np.full_like(s.head, -1)
    nxt2, prv2, img2 = np.full_like(s.nxt, -1), np.full_like(s.prv, -1), np.ones_like(s.img)
    K.build_cells(np.ascontiguousarray(folded), w, nside, cell2, head2, nxt2, prv2, img2)
    assert (img2 == 0).all()
    rebuilt = cell_lists(head2, nxt2, prv2, N)
    frac = folded / w - np.floor(folded / w + 0.5)
    on_face = np.any(np.abs(frac) * w <= eps, axis=0)
    same = ~on_face
    np.testing.assert_array_equal(s.cell[:, same], cell2[:, same])
    strip = lambda m: {c: ps - set(np.flatnonzero(on_face)) for c, ps in m.items()}
    a = {c: ps for c, ps in strip(members).items() if ps}
    b = {c: ps for c, ps in strip(rebuilt).items() if ps}
    assert a == b
