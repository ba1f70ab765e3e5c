"""Properties of the ensemble table and of the seed lists."""
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughgas.core.scene import SceneError
from roughgas.ensemble import ENSEMBLE_COLUMNS, MAX_SEEDS, ensemble_table, parse_seeds


def frame(n, rng):
    t = np.concatenate([[0.0], 0.01 * 10 ** (np.arange(n - 1) / 10)])
    return pd.DataFrame({"t": t, "tau": 2 * t, "T": rng.uniform(0.01, 1, n), "R": rng.uniform(0, 1, n),
                         "collisions_per_particle": np.cumsum(rng.uniform(0, 3, n))})


@settings(max_examples=60, deadline=None)
@given(lengths=st.lists(st.integers(1, 40), min_size=1, max_size=8), seed=st.integers(0, 2 ** 32 - 1))
def test_every_row_averages_all_seeds(lengths, seed):
    rng = np.random.default_rng(seed)
    frames = [frame(n, rng) for n in lengths]
    table = ensemble_table(frames)
    m, n = len(frames), min(lengths)
    assert list(table.columns) == ENSEMBLE_COLUMNS
    # no survivorship bias: the table stops where the first seed stopped
    assert len(table) == n
    assert (table["seeds"] == m).all()
    for k in range(n):
        T = np.array([f["T"].iloc[k] for f in frames])
        R = np.array([f["R"].iloc[k] for f in frames])
        assert table["t"].iloc[k] == frames[0]["t"].iloc[k]
        assert table["T_mean"].iloc[k] == pytest.approx(T.mean(), rel=1e-14)
        assert table["R_mean"].iloc[k] == pytest.approx(R.mean(), rel=1e-14)
        if m > 1:
            assert table["T_sem"].iloc[k] == pytest.approx(T.std(ddof=1) / math.sqrt(m), rel=1e-12, abs=1e-300)
        else:
            assert math.isnan(table["T_sem"].iloc[k])


def test_frames_with_other_sample_times_are_refused():
    rng = np.random.default_rng(1)
    a, b = frame(5, rng), frame(5, rng)
    b.loc[2, "t"] = 123.0
    with pytest.raises(ValueError, match="sample times"):
        ensemble_table([a, b])


def _spec(draw_parts):
    return ",".join(f"{a}-{b}" if b is not None else f"{a}" for a, b in draw_parts)


@given(parts=st.lists(st.tuples(st.integers(0, 5000), st.one_of(st.none(), st.integers(0, 300))),
                      min_size=1, max_size=6))
def test_parse_seeds_is_the_union_of_the_parts(parts):
    parts = [(a, None if d is None else a + d) for a, d in parts]
    expected = set()
    for a, b in parts:
        expected.update(range(a, (a if b is None else b) + 1))
    assert parse_seeds(_spec(parts)) == sorted(expected)
    assert parse_seeds(_spec(parts).replace(",", " , ")) == sorted(expected)


@given(lo=st.integers(1, 10 ** 6), width=st.integers(1, 10 ** 9))
def test_parse_seeds_refuses_a_range_that_goes_down_or_is_too_long(lo, width):
    with pytest.raises(SceneError, match=f"write {lo}-{lo + width}"):
        parse_seeds(f"{lo + width}-{lo}")
    if width >= MAX_SEEDS:
        with pytest.raises(SceneError, match=f"at most {MAX_SEEDS}"):
            parse_seeds(f"{lo}-{lo + width}")
    else:
        assert len(parse_seeds(f"{lo}-{lo + width}")) == width + 1


@given(text=st.text(max_size=12))
def test_parse_seeds_accepts_only_lists_of_seeds(text):
    try:
        seeds = parse_seeds(text)
    except SceneError as e:
        assert "\n" not in str(e)
        return
    assert seeds == sorted(set(seeds)) and seeds and min(seeds) >= 0 and len(seeds) <= MAX_SEEDS
