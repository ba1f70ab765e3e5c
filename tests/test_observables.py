"""The velocity statistics of issue 14: the cumulants a20, a02, a11, vw_alignment and the
distributions (roughgas run --distributions).

Standard errors used below (delta method, independent Maxwellian velocities and spins, N
particles, c = v - V with k = D translational and d_r = 2D - 3 rotational components):

* a20: sqrt(8 / (D (D+2) N)); a02: sqrt(8 / (d_r (d_r+2) N))  [with X = c^2/<c^2> - 1, Y = c^4/<c^4> - 1
  the linearised estimator is (D/(D+2)) (Y - 2X); Var = 8/(D(D+2)) per particle, from the chi-square
  moments E c^2k of k = D components];
* a11: sqrt(4 / (D d_r N))  [linearised: a b with a = c^2/<c^2> - 1, b = w^2/<w^2> - 1 independent,
  Var = (2/D)(2/d_r)];
* vw_alignment (3D): sqrt(20 / (81 N))  [linearised: c^2 w^2 (cos^2 theta - 1/3) / (<c^2><w^2>), with
  E c^4 = E w^4 = 15, <c^2> = <w^2> = 3, E (cos^2 - 1/3)^2 = 1/5 - 1/9 = 4/45: 15 * 15 * 4/45 / 81].

test_standard_errors_match_repeated_draws checks these formulas against the spread of repeated
draws, so the 4-sigma bounds of test_maxwellian_values_vanish are bounds derived, not guessed.
"""
import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats

from roughgas.cli import main
from roughgas.core.engine import Snapshot
from roughgas.core.observables import BIN_WIDTH, MIN_X_MAX, OBSERVABLES, distribution
from roughgas.core.scene import SceneError, scene_from_dict
from roughgas.runner import CheckpointError, Runner, load_checkpoint, run

NEW = ("a20", "a02", "a11", "vw_alignment")
SIGMAS = 4.0  # two-sided p = 6e-5 per check
COLUMNS = ["t", "tau", "quantity", "x", "density"]


def snap(v, w=None):
    return Snapshot(0.0, np.zeros_like(v), np.asarray(v, float), None if w is None else np.asarray(w, float), 10.0)


def values(s, names=NEW):
    return {n: OBSERVABLES[n].function(s, None) for n in names
            if not (n == "vw_alignment" and s.velocities.shape[1] != 3)}


def standard_errors(D, N):
    dr = 2 * D - 3
    se = {"a20": math.sqrt(8 / (D * (D + 2) * N)), "a02": math.sqrt(8 / (dr * (dr + 2) * N)),
          "a11": math.sqrt(4 / (D * dr * N))}
    if D == 3:
        se["vw_alignment"] = math.sqrt(20 / (81 * N))
    return se


EXPECTED = {"a20": 0.0, "a02": 0.0, "a11": 0.0, "vw_alignment": 1.0 / 3.0}


def gaussian(rng, D, N, drift=(0.7, -1.3, 2.1)):
    """Independent Maxwellian velocities (with a drift and a scale, which nothing may depend on)
    and spins."""
    v = 1.7 * rng.standard_normal((N, D)) + np.asarray(drift[:D])
    w = 2.3 * rng.standard_normal((N, 2 * D - 3))
    return v, w


# ---- the cumulants ----------------------------------------------------------------------------
@pytest.mark.parametrize("D", [2, 3])
def test_maxwellian_values_vanish(D):
    N = 10 ** 6
    v, w = gaussian(np.random.default_rng(20240 + D), D, N)
    got = values(snap(v, w))
    se = standard_errors(D, N)
    assert set(got) == set(se)
    for name, x in got.items():
        assert abs(x - EXPECTED[name]) < SIGMAS * se[name], (name, x, se[name])


@pytest.mark.parametrize("D", [2, 3])
def test_standard_errors_match_repeated_draws(D):
    """The spread over M = 800 draws of N = 2000 against the delta-method formulas.  The ratio
    std / SE has a relative standard error of 1/sqrt(2(M-1)) = 2.5 % for a Gaussian estimator;
    measured over 10 seeds it is 2.3-3.3 % (the estimators have heavier tails), so 12 % is at
    least 3.6 of it; the O(1/N) corrections of the delta method (mean ratios 0.985-1.004
    measured) are far below."""
    N, M = 2000, 800
    rng = np.random.default_rng(77 + D)
    draws = pd.DataFrame([values(snap(*gaussian(rng, D, N))) for _ in range(M)])
    se = standard_errors(D, N)
    for name in se:
        ratio = draws[name].std(ddof=1) / se[name]
        assert 0.88 < ratio < 1.12, (name, ratio)
        # the mean is unbiased within its own error as well
        assert abs(draws[name].mean() - EXPECTED[name]) < SIGMAS * se[name] / math.sqrt(M), name


def test_exact_values_of_hand_made_states():
    # all speeds equal, all spin magnitudes equal, centre of mass at rest
    v2 = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    got = values(snap(v2, [[1], [-1], [1], [-1]]))
    assert got == pytest.approx({"a20": 2 / 4 - 1, "a02": 1 / 3 - 1, "a11": 0.0}, abs=1e-15)
    v3 = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    got = values(snap(v3, v3))  # spins parallel to the velocities
    assert got == pytest.approx({"a20": 3 / 5 - 1, "a02": 3 / 5 - 1, "a11": 0.0, "vw_alignment": 1.0},
                                abs=1e-15)
    perp = [[0, 1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [1, 0, 0], [1, 0, 0]]
    assert values(snap(v3, perp))["vw_alignment"] == 0.0
    # speeds and spins correlated: |c| and |w| in {1, 2} together: <c^2 w^2> = 8.5, <c^2> = <w^2> = 2.5
    got = values(snap([[1, 0], [-1, 0], [2, 0], [-2, 0]], [[1], [1], [2], [2]]))
    assert got == pytest.approx({"a20": 0.5 * 8.5 / 6.25 - 1, "a02": 8.5 / 6.25 / 3 - 1,
                                 "a11": 8.5 / 6.25 - 1}, abs=1e-15)


@pytest.mark.parametrize("D", [2, 3])
def test_invariant_under_a_uniform_velocity(D):
    """Velocities relative to the centre of mass: a uniform velocity changes nothing (within
    rounding), unlike the uncentred kurtosis."""
    v, w = gaussian(np.random.default_rng(5), D, 5000, drift=(0.0, 0.0, 0.0))
    v -= v.mean(axis=0)
    a = values(snap(v, w), NEW + ("kurtosis",))
    b = values(snap(v + np.array([3.0, -4.5, 1.25][:D]), w), NEW + ("kurtosis",))
    for name in a:
        if name != "kurtosis":
            assert b[name] == pytest.approx(a[name], rel=1e-12, abs=1e-13), name
    assert abs(b["kurtosis"] - a["kurtosis"]) > 0.1


@pytest.mark.parametrize("D", [2, 3])
def test_nan_without_spins_or_with_zero_spins_and_no_warning(D, capfd):
    v, _ = gaussian(np.random.default_rng(9), D, 1000)
    with warnings.catch_warnings(), np.errstate(all="raise"):
        warnings.simplefilter("error")
        for w in (None, np.zeros((1000, 2 * D - 3))):
            got = values(snap(v, w))
            assert math.isfinite(got.pop("a20"))
            assert got and all(math.isnan(x) for x in got.values()), got
        # all velocities equal: <c^2> = 0, a20 is 0/0
        assert math.isnan(values(snap(np.ones((10, D))))["a20"])
    assert capfd.readouterr().err == ""


def test_vw_alignment_is_refused_in_2d(tmp_path, capsys):
    with pytest.raises(SceneError, match="only in 3D"):
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.2, observables=["vw_alignment"]))
    out = tmp_path / "o"
    assert main(["run", "--out", str(out), "--quiet", "--set", 'observables=["a20","vw_alignment"]']) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "vw_alignment" in err and "3D" in err
    assert not out.exists()


ROUGH_3D = dict(dimension=3, particles=125, volume_fraction=0.1, restitution=0.8,
                tangential_restitution=0.2, equilibration=5.0,
                observables=["a20", "a02", "a11", "vw_alignment", "kurtosis"],
                stop={"collisions_per_particle": 30, "temperature": 1e-3, "time": 1e6})


def test_both_engines_give_identical_columns_and_distributions():
    sc = scene_from_dict(ROUGH_3D)
    fast, ref = (run(sc, engine=e, distributions=True) for e in ("fast", "reference"))
    assert list(fast.samples.columns[-5:]) == ROUGH_3D["observables"]
    assert fast.energies_csv() == ref.energies_csv()
    assert fast.distributions_csv() == ref.distributions_csv()
    s = fast.samples
    # NaN exactly where R = 0 (after the quench, until the first rough collision)
    rot = s["R"] > 0
    assert not rot.iloc[0] and rot.iloc[-1] and s["a20"].notna().all()
    assert s.loc[rot, list(NEW)].notna().all().all() and s.loc[~rot, list(NEW[1:])].isna().all().all()


# ---- the distributions ------------------------------------------------------------------------
def maxwell_cdf(x, k):
    """The cdf of |X| / sqrt(2 <X^2>/k), X Gaussian with k components (k = 1, 2, 3)."""
    if k == 1:
        return special.erf(x)
    if k == 2:
        return 1 - np.exp(-x * x)
    return special.erf(x) - 2 * x * np.exp(-x * x) / math.sqrt(math.pi)


def chi_square_p(counts, k):
    """Pearson's chi-square of histogram counts (bins of BIN_WIDTH from 0) against the Maxwell
    distribution of k components, bins merged until each expects at least 5; the p-value."""
    counts = np.asarray(counts, float)
    N = counts.sum()
    edges = np.arange(len(counts) + 1) * BIN_WIDTH
    p = np.diff(maxwell_cdf(edges, k))
    p[-1] += 1 - maxwell_cdf(edges[-1], k)
    obs, exp, o, e = [], [], 0.0, 0.0
    for ci, pi in zip(counts, p):
        o, e = o + ci, e + N * pi
        if e >= 5:
            obs.append(o), exp.append(e)
            o, e = 0.0, 0.0
    obs[-1] += o
    exp[-1] += e
    obs, exp = np.array(obs), np.array(exp)
    return stats.chi2.sf(float(np.sum((obs - exp) ** 2 / exp)), len(obs) - 1)


P_MIN = 1e-3  # a Maxwellian fails a check at this p-value once in a thousand seeds


@pytest.mark.parametrize("D", [2, 3])
def test_thermal_units_and_chi_square_on_gaussian_draws(D):
    v, w = gaussian(np.random.default_rng(31 + D), D, 10 ** 5)
    s = snap(v, w)
    cv, cw = distribution(s, None, "v"), distribution(s, None, "omega")
    assert cv.sum() == cw.sum() == 10 ** 5 and len(cv) >= MIN_X_MAX / BIN_WIDTH
    assert chi_square_p(cv, D) > P_MIN and chi_square_p(cw, 2 * D - 3) > P_MIN
    # the check has power: uniform velocities in a cube, or spins of the other dimension, fail it
    u = np.random.default_rng(1).uniform(-1, 1, (10 ** 5, D))
    assert chi_square_p(distribution(snap(u), None, "v"), D) < 1e-12
    assert chi_square_p(cw, 1 if D == 3 else 3) < 1e-12


def test_bins_cover_the_largest_value_and_equal_speeds():
    v, _ = gaussian(np.random.default_rng(3), 3, 1000, drift=(0.0, 0.0, 0.0))
    v[17] = [40.0, 0.0, 0.0]
    c = distribution(snap(v), None, "v")
    V = v.mean(axis=0)
    x17 = np.linalg.norm(v[17] - V) / math.sqrt(2 * np.sum((v - V) ** 2) / (3 * 1000))
    assert x17 > MIN_X_MAX and c.sum() == 1000 and c[-1] == 1
    assert (len(c) - 1) * BIN_WIDTH <= x17 < len(c) * BIN_WIDTH
    # all speeds equal (sqrt(D/2) thermal units): one full bin
    v3 = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    c = distribution(snap(v3), None, "v")
    assert c[int(math.sqrt(1.5) / BIN_WIDTH)] == 6 and c.sum() == 6
    assert distribution(snap(v3), None, "omega") is None
    assert distribution(snap(v3, np.zeros((6, 3))), None, "omega") is None


SMALL = ["--set", "particles=300", "--set", "stop.temperature=0.05",
         "--set", "tangential_restitution=0.3"]


def expected_samples(energies: pd.DataFrame) -> list[int]:
    """The first sample, the first of each decade of tau, the last."""
    tau = energies["tau"].to_numpy()
    dec = [math.floor(math.log10(t)) if t > 0 else -math.inf for t in tau]
    keep = [0] + [k for k in range(1, len(tau)) if dec[k] > dec[k - 1]]
    return sorted(set(keep) | {len(tau) - 1})


def check_distributions(folder, N):
    e = pd.read_csv(folder / "energies.csv")
    d = pd.read_csv(folder / "distributions.csv")
    assert list(d.columns) == COLUMNS
    assert set(d["quantity"]) == {"v", "omega"}
    ks = expected_samples(e)
    assert sorted(set(d["t"])) == sorted(e["t"].iloc[ks])
    for (t, q), g in d.groupby(["t", "quantity"]):
        x = g["x"].to_numpy()
        assert np.allclose(x, (np.arange(len(x)) + 0.5) * BIN_WIDTH, rtol=0, atol=1e-15)
        assert x[-1] > MIN_X_MAX - BIN_WIDTH
        assert float(np.sum(g["density"]) * BIN_WIDTH) == pytest.approx(1.0, abs=1e-12)
        counts = g["density"].to_numpy() * N * BIN_WIDTH
        assert np.allclose(counts, np.round(counts), atol=1e-9) and round(counts.sum()) == N
    # omega is skipped (not NaN rows) at R = 0, right after the quench, and present after it
    assert set(d.loc[d["t"] == 0, "quantity"]) == {"v"}
    assert all(set(d.loc[d["t"] == t, "quantity"]) == {"v", "omega"} for t in set(d["t"]) - {0.0})
    assert d["density"].notna().all()
    return d


def test_cli_distributions_file_and_nothing_without_the_flag(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "--out", str(a), "--quiet", "--distributions", *SMALL]) == 0
    assert main(["run", "--out", str(b), "--quiet", *SMALL]) == 0
    d = check_distributions(a, 300)
    assert len(set(d["t"])) >= 5
    assert not (b / "distributions.csv").exists()
    # asking for them changes nothing else
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()
    # --force without the flag leaves no stale distributions.csv behind
    assert main(["run", "--out", str(a), "--quiet", "--force", *SMALL]) == 0
    assert not (a / "distributions.csv").exists()


def test_distributions_are_refused_with_seeds(tmp_path, capsys):
    out = tmp_path / "e"
    assert main(["run", "--out", str(out), "--quiet", "--distributions", "--seeds", "1-2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--distributions" in err and not out.exists()


@pytest.mark.parametrize("D,vf", [(2, 0.25), (3, 0.1)])
def test_first_sample_is_maxwellian(D, vf):
    """Right after the quench (the equilibrated elastic state) the speeds follow the Maxwell
    distribution of D components in thermal units."""
    sc = scene_from_dict(dict(dimension=D, particles=4000, volume_fraction=vf, restitution=0.9,
                              tangential_restitution=0.0, seed=3,
                              stop={"time": 1e-3, "temperature": 1e-3, "collisions_per_particle": 1e4}))
    traj = run(sc, distributions=True)
    d = traj.distributions
    assert set(d["t"]) == {0.0} and set(d["quantity"]) == {"v"}
    counts = np.round(d["density"].to_numpy() * 4000 * BIN_WIDTH)
    assert counts.sum() == 4000
    assert chi_square_p(counts, D) > P_MIN


def _cli(args, capsys):
    rc = main(args)
    return rc, capsys.readouterr().err


def test_interrupt_then_resume_writes_the_same_distributions(tmp_path, monkeypatch, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "--out", str(b), "--quiet", "--distributions", *SMALL]) == 0
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "2000")
    rc, err = _cli(["run", "--out", str(a), "--distributions", *SMALL], capsys)
    assert rc == 130 and "checkpoint" in err and not (a / "distributions.csv").exists()
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    assert main(["resume", str(a), "--quiet"]) == 0
    assert (a / "distributions.csv").read_bytes() == (b / "distributions.csv").read_bytes()
    assert (a / "energies.csv").read_bytes() == (b / "energies.csv").read_bytes()


def test_resume_after_the_last_sample_keeps_it(tmp_path, monkeypatch, capsys):
    """Interrupted after the last sample of a run that the collision stop ends: the last
    sample's histograms come from the checkpoint only."""
    a, b = tmp_path / "a", tmp_path / "b"
    args = [*SMALL, "--set", "stop.collisions_per_particle=20", "--set", "sampling.per_decade=2"]
    assert main(["run", "--out", str(b), "--quiet", "--distributions", *args]) == 0
    assert json.loads((b / "run.json").read_text())["stopped_by"] == "collisions_per_particle"
    e = pd.read_csv(b / "energies.csv")
    c_last = e["collisions_per_particle"].iloc[-1]
    assert 20 - c_last > 2  # room for a checkpoint every 0.5 collisions per particle in between
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", str(int((c_last + 1) * 300 / 2)))
    rc, _ = _cli(["run", "--out", str(a), "--distributions", "--checkpoint-every", "0.5", *args], capsys)
    assert rc == 130
    ck = load_checkpoint(a)
    assert ck["meta"]["next_sample"] == len(e) and ck["meta"]["distributions"]["latest"]
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    assert main(["resume", str(a), "--quiet"]) == 0
    assert (a / "distributions.csv").read_bytes() == (b / "distributions.csv").read_bytes()
    check_distributions(a, 300)


def test_distributions_cannot_be_added_to_a_resumed_run(tmp_path, monkeypatch, capsys):
    a = tmp_path / "a"
    monkeypatch.setenv("ROUGHGAS_INTERRUPT_AFTER", "2000")
    assert _cli(["run", "--out", str(a), *SMALL], capsys)[0] == 130
    monkeypatch.delenv("ROUGHGAS_INTERRUPT_AFTER")
    ck = load_checkpoint(a)
    with pytest.raises(CheckpointError, match="without distributions"):
        Runner(ck["scene"], a, distributions=True).run(ck)


@pytest.mark.parametrize("D", [2, 3])
def test_cumulants_do_not_depend_on_how_far_the_gas_has_cooled(D):
    """Scale-free in floating point too: velocities and spins of a gas cooled to T ~ 1e-300
    (DSMC keeps cooling exactly that far; their fourth powers underflow, which made a20 drift
    to -0.5 and then NaN) give the cumulants bit for bit of the same gas at T ~ 1, and so does a
    gas at T ~ 1e300 (whose fourth powers overflow)."""
    rng = np.random.default_rng(7)
    N = 500
    v = rng.standard_normal((N, D)) * (1.0 + rng.random((N, 1)))
    w = rng.standard_normal((N, 1 if D == 2 else 3)) * (0.5 + rng.random((N, 1)))
    names = [n for n in NEW + ("kurtosis",) if D in OBSERVABLES[n].dimensions]
    ref = {n: OBSERVABLES[n].function(snap(v, w), None) for n in names}
    assert all(math.isfinite(x) for x in ref.values())
    for k in (-500, -1000, 480, 900):
        f = math.ldexp(1.0, k)
        g = math.ldexp(1.0, -k // 2)   # the spins on a scale of their own
        got = {n: OBSERVABLES[n].function(snap(v * f, w * g), None) for n in names}
        assert got == ref, (k, got, ref)


@pytest.mark.parametrize("D", [2, 3])
def test_cumulants_of_subnormal_spins_and_of_a_gas_at_rest(D):
    """Spins below 2^-1024 (subnormal floats: the power of two that scales them up is beyond the
    float64 range, and math.ldexp raised OverflowError for it): integers times 2^-1060 are
    exact subnormals, and give the cumulants of the integers bit for bit.  A gas at rest gives
    NaN, not an error."""
    rng = np.random.default_rng(11)
    N = 300
    v = rng.standard_normal((N, D))
    k = rng.integers(-4000, 4000, size=(N, 1 if D == 2 else 3)).astype(float)
    tiny = k * math.ldexp(1.0, -1060)
    assert 0.0 < np.max(np.abs(tiny)) < math.ldexp(1.0, -1024)
    assert np.array_equal(tiny * math.ldexp(1.0, 1000) * math.ldexp(1.0, 60), k)   # exact
    names = [n for n in ("a02", "a11", "vw_alignment") if D in OBSERVABLES[n].dimensions]
    for n in names:
        got = OBSERVABLES[n].function(snap(v, tiny), None)
        want = OBSERVABLES[n].function(snap(v, k), None)
        assert math.isfinite(want) and got == want, (n, got, want)
    rest = np.zeros((N, D))
    for n in ("a20", "kurtosis"):
        assert math.isnan(OBSERVABLES[n].function(snap(rest, None), None)), n


def test_a_stop_temperature_below_the_normal_floats_is_refused():
    with pytest.raises(SceneError, match="smallest normal float64"):
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1,
                             stop={"temperature": 1e-310}))
    # the last sample may lie 10^(2/per_decade) below the stop value: with one sample per
    # decade the bound is 4 * 2.2e-308 * 100 = 8.9e-306
    with pytest.raises(SceneError, match="smallest normal float64"):
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1,
                             sampling={"per_decade": 1}, stop={"temperature": 1e-306}))
    scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1,
                         sampling={"per_decade": 1}, stop={"temperature": 1e-305}))


def test_the_lowest_accepted_stop_temperature_writes_normal_floats_only():
    """DSMC (which cools exactly that far), r = 0.5, one sample per decade, stopped at the lowest
    accepted stop.temperature: every T written is a normal float64, and the last is below the
    stop value (the run stopped on temperature)."""
    import sys

    sc = scene_from_dict(dict(dimension=2, particles=500, volume_fraction=0.01, restitution=0.5,
                              tangential_restitution=-1.0, sampling={"per_decade": 1},
                              stop={"temperature": 1e-305, "time": 1e300,
                                    "collisions_per_particle": 1e6}))
    T = run(sc, engine="dsmc").samples["T"].to_numpy()
    assert T[-1] <= 1e-305 < T[-2]
    assert np.all(T >= sys.float_info.min), T.min()
