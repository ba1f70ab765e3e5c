"""The Sonine cooling state against the DSMC engine (molecular chaos exactly, any distribution).

``python tests/test_sonine_dsmc.py`` reruns the measurement and rewrites
verification/data/sonine_vs_dsmc.csv (about 10 minutes on one core).  What is measured, per
(D, r, beta): SEEDS independent DSMC runs of N = PARTICLES particles from the quench (R = 0,
Maxwellian velocities after the elastic equilibration of the scene), each to
C_END collisions per particle; the late-time window C_START <= collisions per particle <= C_END
(the cooling state has relaxed: the relaxation of T/R and of the cumulants takes a few to ~15
collisions per particle for these parameters, C_START is several times that) is averaged per
run, and the mean and standard error over the runs are reported (the runs are independent; the
samples within one run are not, so only the spread between runs enters the error).

The tests here read that file: they assert that it is the output of the current theory (the
hcs columns are recomputed) and the accuracy of the Sonine K that the file shows, where the
approximation holds (r >= 0.8, beta >= -0.5), each up to MARGIN_SE standard errors of DSMC.
The validation test reruns one case.  ``python tests/test_sonine_dsmc.py --first-seed 9 --out
FILE`` measures anew with other seeds; ``ROUGHGAS_SONINE_DSMC_CSV=FILE pytest
tests/test_sonine_dsmc.py`` then checks the theory against that independent measurement.
"""
from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from roughgas.theory import constants, sonine

ROOT = Path(__file__).resolve().parent.parent
CSV = ROOT / "verification" / "data" / "sonine_vs_dsmc.csv"
SCENES = {2: ROOT / "scenes" / "2d_dilute.toml", 3: ROOT / "scenes" / "3d_dilute.toml"}
PARTICLES = 25_000
SEEDS = tuple(range(1, 9))
C_START, C_END = 100.0, 400.0
CASES = ([(d, r, b) for d in (2, 3) for r in (0.9, 0.99) for b in (-0.5, 0.0, 0.5, 1.0)]
         # r = 0.8, the lower end of where the approximation holds (beta = -0.5 breaks down there)
         + [(d, 0.8, b) for d in (2, 3) for b in (0.0, 0.5, 1.0)])
#: two points where hcs raises SonineBreakdown (a02 beyond the bound), measured the same way
#: with 4 seeds over 200-600 collisions per particle: is the true distribution far from Gaussian?
BREAKDOWN_CASES = [(2, 0.8, -0.5), (3, 0.8, -0.5)]
BREAKDOWN_SEEDS = tuple(range(1, 5))
BREAKDOWN_WINDOW = (200.0, 600.0)
#: the accuracy of the Sonine K against DSMC, as measured over CASES (the file of 2026-12-16:
#: the largest |K_sonine/K_dsmc - 1| is 0.56 %, at D = 3, r = 0.8, beta = 0 (0.52 % over r = 0.9,
#: 0.99, at D = 2, r = 0.99, beta = 0); the Gaussian K of Eqs. 17/22 is off by up to 7.6 %, at D = 2,
#: r = 0.8, beta = 0; the second file, seeds 9-16: 0.59 %, at D = 2, r = 0.9, beta = 0, where
#: the first has 0.45 %).  Not chosen to make anything pass: a change of the theory or of the
#: engine that makes it worse by more than the margin below fails here.
K_ACCURACY = 0.006
#: The accuracies here are claims about the true (molecular-chaos) values, which DSMC measures
#: with a standard error: a measurement refutes a claim only where it exceeds it by more than
#: MARGIN_SE standard errors (one-sided, for a t-distribution of 7 degrees of freedom, about
#: 0.3 % per check where the true deviation equals the accuracy).  Without it a re-measurement
#: with other seeds would fail by noise alone: the largest deviations of the first file lie
#: 0.17-0.86 se below the accuracies, those of the second 0.12-0.36 se below (K, a02, b) and
#: 1.34 and 0.47 se above (a20, a11).  The resolution this leaves: 4 se are 0.09-0.40 % of K
#: and up to 0.43 of a cumulant's accuracy (b); a worsening smaller than that passes.
MARGIN_SE = 4.0


def dsmc_window(dim, r, beta, seed, particles=PARTICLES, c_start=C_START, c_end=C_END):
    """Late-time means of K = T/R, a20, a02, a11 and (3D) b of one DSMC run."""
    import roughgas

    obs = '["a20","a02","a11","vw_alignment"]' if dim == 3 else '["a20","a02","a11"]'
    sc = roughgas.load_scene(SCENES[dim], [
        f"restitution={r}", f"tangential_restitution={beta}", f"particles={particles}",
        f"seed={seed}", f"observables={obs}", f"stop.collisions_per_particle={c_end}",
        "stop.temperature=1e-300", "stop.time=1e300", "sampling.per_decade=40"])
    df = roughgas.run(sc, engine="dsmc").samples
    w = df[df["collisions_per_particle"] >= c_start]
    out = {"K": float((w["T"] / w["R"]).mean()), "a20": float(w["a20"].mean()),
           "a02": float(w["a02"].mean()), "a11": float(w["a11"].mean()), "samples": len(w)}
    if dim == 3:
        # b = (6/5)(1 + a11)(vw_alignment - 1/3), exactly (theory/sonine.py)
        out["b"] = float((1.2 * (1.0 + w["a11"]) * (w["vw_alignment"] - 1.0 / 3.0)).mean())
    else:
        out["b"] = 0.0
    return out


def theory_row(dim, r, beta):
    row = {"dim": dim, "r": r, "beta": beta, "K_gauss": constants(dim, r, beta).K}
    try:
        h = sonine.hcs(dim, r, beta)
        row.update(K_sonine=h.K, a20_sonine=h.a20, a02_sonine=h.a02, a11_sonine=h.a11,
                   b_sonine=h.b, zeta_ratio=h.zeta_ratio, breakdown="")
    except sonine.SonineBreakdown as e:
        row.update(K_sonine=math.nan, a20_sonine=math.nan, a02_sonine=math.nan,
                   a11_sonine=math.nan, b_sonine=math.nan, zeta_ratio=math.nan, breakdown=str(e))
    return row


def measure(cases=CASES, seeds=SEEDS, log=print, window=(C_START, C_END)):
    rows = []
    for dim, r, beta in cases:
        runs = [dsmc_window(dim, r, beta, s, c_start=window[0], c_end=window[1]) for s in seeds]
        row = theory_row(dim, r, beta)
        for k in ("K", "a20", "a02", "a11", "b"):
            x = np.array([u[k] for u in runs])
            row[f"{k}_dsmc"] = float(x.mean())
            row[f"{k}_dsmc_se"] = float(x.std(ddof=1) / math.sqrt(len(x)))
        row["seeds"] = len(seeds)
        row["particles"] = PARTICLES
        row["window"] = f"{window[0]:g}-{window[1]:g} collisions per particle"
        rows.append(row)
        log(", ".join(f"{k}={v:.5g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()
                      if k != "breakdown"))
    cols = ["dim", "r", "beta", "K_gauss", "K_sonine", "K_dsmc", "K_dsmc_se",
            "a20_sonine", "a20_dsmc", "a20_dsmc_se", "a02_sonine", "a02_dsmc", "a02_dsmc_se",
            "a11_sonine", "a11_dsmc", "a11_dsmc_se", "b_sonine", "b_dsmc", "b_dsmc_se",
            "zeta_ratio", "seeds", "particles", "window", "breakdown"]
    return pd.DataFrame(rows, columns=cols)


# ------------------------------------------------------------------------------ tests --
#: a second, independent measurement: seeds 9-16 (9-12 for BREAKDOWN_CASES), made with
#: ``python tests/test_sonine_dsmc.py --first-seed 9 --out verification/data/sonine_vs_dsmc_seeds9.csv``
#: (2026-12-21).  Every test below runs on both files: the accuracies hold for either.
CSV_SEEDS9 = CSV.with_name("sonine_vs_dsmc_seeds9.csv")
#: the tests read this file instead when the variable names one (a re-measurement of yours)
ENV_CSV = "ROUGHGAS_SONINE_DSMC_CSV"
USER_CSV = [Path(os.environ[ENV_CSV])] if os.environ.get(ENV_CSV) else []
DATA_FILES = USER_CSV or [CSV, CSV_SEEDS9]
on_each_file = pytest.mark.parametrize("csv", DATA_FILES, ids=[f.name for f in DATA_FILES])


def _table(csv=CSV):
    return pd.read_csv(csv, keep_default_na=True)


@pytest.mark.parametrize("other", [CSV_SEEDS9] + USER_CSV, ids=lambda f: f.name)
def test_the_measurements_agree(other):
    """The committed measurements (other seeds, the same protocol; and a file named by
    ROUGHGAS_SONINE_DSMC_CSV) agree with the first within 5 standard errors of their difference
    in every case and quantity, and their differences scatter as their standard errors say (rms
    of the z-scores below 2; measured for the committed two: 0.9 to 1.3)."""
    a, b = _table(CSV), _table(other)
    assert a[["dim", "r", "beta"]].equals(b[["dim", "r", "beta"]])
    for k in ("K", "a20", "a02", "a11", "b"):
        se = np.hypot(a[f"{k}_dsmc_se"], b[f"{k}_dsmc_se"])
        resolved = se > 0  # b is 0 +- 0 in 2D
        z = ((b[f"{k}_dsmc"] - a[f"{k}_dsmc"]) / se)[resolved]
        assert np.all(np.abs(z) <= 5), (k, z.abs().max())
        assert math.sqrt(float(np.mean(z ** 2))) < 2, k


@on_each_file
def test_file_is_the_current_theory(csv):
    """The theory columns of the file are what hcs gives now (the file is not stale)."""
    df = _table(csv)
    assert [tuple(x) for x in df[["dim", "r", "beta"]].itertuples(index=False)] == \
        CASES + BREAKDOWN_CASES
    for _, row in df.iterrows():
        now = theory_row(int(row["dim"]), row["r"], row["beta"])
        for k in ("K_gauss", "K_sonine", "a20_sonine", "a02_sonine", "a11_sonine", "b_sonine",
                  "zeta_ratio"):
            assert row[k] == pytest.approx(now[k], rel=1e-9, abs=1e-12, nan_ok=True), \
                (row["dim"], row["r"], row["beta"], k)
        assert (str(row["breakdown"]) if isinstance(row["breakdown"], str) else "") == now["breakdown"]


@on_each_file
def test_sonine_K_accuracy_against_dsmc(csv):
    """Where the approximation holds (r >= 0.8, beta >= -0.5): |K_sonine/K_dsmc - 1| <=
    K_ACCURACY (plus MARGIN_SE relative standard errors of K_dsmc) for every case, and the
    Sonine K is closer to DSMC than the Gaussian K wherever the Gaussian one is off by more
    than 5 standard errors."""
    df = _table(csv)
    held = df[(df["r"] >= 0.8) & (df["beta"] >= -0.5) & df["breakdown"].isna()]
    assert len(held) == len(CASES)
    for _, row in held.iterrows():
        dev = abs(row["K_sonine"] / row["K_dsmc"] - 1)
        assert dev <= K_ACCURACY + MARGIN_SE * row["K_dsmc_se"] / row["K_dsmc"], \
            (row["dim"], row["r"], row["beta"], dev)
        gauss = abs(row["K_gauss"] - row["K_dsmc"])
        if gauss > 5 * row["K_dsmc_se"]:
            assert abs(row["K_sonine"] - row["K_dsmc"]) < gauss


#: the absolute accuracy of the Sonine cumulants against DSMC, as measured over CASES (the file of
#: 2026-12-16; the largest |Sonine - DSMC| and where): a20 4.9e-3 (D = 2, r = 0.8, beta = 0; the
#: linear theory's a20 is less negative than DSMC's in every case), a02 0.052, a11 8.1e-3 and
#: b 3.4e-3 (all at D = 3, r = 0.8, beta = 0; over r = 0.9, 0.99 alone: a02 8.2e-3, b 0.95e-3).
#: The second file (seeds 9-16) has a20 5.4e-3 and a11 8.3e-3 at the same cases, beyond these by
#: 1.3 and 0.5 of their standard errors: the values are the accuracies, MARGIN_SE the noise.
#: Where the true cumulant is smaller than this, the Sonine value may have the other sign (it has
#: at D = 2, r = 0.8, beta = 0 for a20 and D = 3, r = 0.8, beta = 1 for b).
CUMULANT_ACCURACY = {"a20": 0.005, "a02": 0.053, "a11": 0.0082, "b": 0.0034}


@on_each_file
def test_cumulant_accuracy_and_signs_against_dsmc(csv):
    """Every cumulant is within CUMULANT_ACCURACY (plus MARGIN_SE standard errors) of DSMC's;
    and where the Sonine value exceeds that accuracy (it is then resolved by the theory) and
    DSMC resolves it (|value| > 5 standard errors), the two have one sign."""
    df = _table(csv)
    for _, row in df[df["breakdown"].isna()].iterrows():
        for k in ("a20", "a02", "a11", "b"):
            m, se, th = row[f"{k}_dsmc"], row[f"{k}_dsmc_se"], row[f"{k}_sonine"]
            assert abs(th - m) <= CUMULANT_ACCURACY[k] + MARGIN_SE * se, \
                (row["dim"], row["r"], row["beta"], k, th, m)
            if abs(m) > 5 * se and se > 0 and abs(th) > CUMULANT_ACCURACY[k]:
                assert np.sign(m) == np.sign(th), (row["dim"], row["r"], row["beta"], k)


@on_each_file
def test_breakdown_is_real(csv):
    """Where hcs raises SonineBreakdown because a cumulant exceeds CUMULANT_BOUND (r = 0.8,
    beta = -0.5 in 2D and 3D, although inside r >= 0.8, beta >= -0.5), DSMC's a02 is indeed
    beyond that bound (0.94 in 2D, 1.10 in 3D): the spins are far from Gaussian there, not
    only the approximation's prediction."""
    df = _table(csv)
    rows = df[df["breakdown"].notna()]
    assert len(rows) == len(BREAKDOWN_CASES)
    for _, row in rows.iterrows():
        assert "a02" in row["breakdown"]
        assert row["a02_dsmc"] - 5 * row["a02_dsmc_se"] > sonine.CUMULANT_BOUND


@pytest.mark.validation
@pytest.mark.parametrize("case", [(2, 0.99, 0.0), (3, 0.9, -0.5)])
def test_dsmc_rerun_reproduces_file(case):
    """Rerunning a case (8 seeds, N = 25 000, about 15 s each) gives the file's DSMC numbers
    within 5 standard errors of the difference."""
    df = _table()
    row = df[(df["dim"] == case[0]) & (df["r"] == case[1]) & (df["beta"] == case[2])].iloc[0]
    new = measure([case], log=lambda *_: None).iloc[0]
    for k in ("K", "a20", "a02", "a11", "b"):
        se = math.hypot(row[f"{k}_dsmc_se"], new[f"{k}_dsmc_se"])
        assert abs(new[f"{k}_dsmc"] - row[f"{k}_dsmc"]) <= 5 * se + 1e-15, k


@pytest.mark.validation
@pytest.mark.parametrize("dim", (2, 3))
def test_time_dependent_sonine_against_dsmc(dim):
    """The time-dependent Sonine theory (solve, from the quench) against one DSMC run
    (N = 50 000, r = 0.9, beta = 0, 100 collisions per particle): at every sample with
    tau >= 100 (the cooling state) R of the Sonine theory is closer to DSMC than R of the
    Gaussian theory (Eqs. 15/21), and T agrees to 1 %.  Measured (3D, tau = 957): R_dsmc =
    1.148e-4, R_sonine = 1.145e-4, R_gauss = 1.213e-4."""
    import roughgas
    from roughgas.theory import solve

    obs = '["a20","a02","a11"]'
    sc = roughgas.load_scene(SCENES[dim], [
        "restitution=0.9", "tangential_restitution=0.0", "particles=50000",
        f"observables={obs}", "stop.collisions_per_particle=100", "stop.temperature=1e-300",
        "stop.time=1e300", "sampling.per_decade=5"])
    df = roughgas.run(sc, engine="dsmc").samples
    df = df[df["tau"] >= 100]
    assert len(df) >= 5
    son = sonine.solve(dim, 0.9, 0.0, df["tau"].to_numpy())
    gau = solve(dim, 0.9, 0.0, df["tau"].to_numpy())
    Rd = df["R"].to_numpy()
    assert np.all(np.abs(np.log(Rd / son["R"].to_numpy())) < np.abs(np.log(Rd / gau["R"].to_numpy())))
    assert np.all(np.abs(df["T"].to_numpy() / son["T"].to_numpy() - 1) < 0.01)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="rerun the measurement behind " + str(CSV))
    ap.add_argument("--out", type=Path, default=CSV, help="where to write (default: the file "
                    "the tests read)")
    ap.add_argument("--first-seed", type=int, default=SEEDS[0],
                    help="seeds first-seed, first-seed + 1, ... (as many as SEEDS, "
                         "BREAKDOWN_SEEDS): other seeds give an independent measurement, which "
                         f"the tests check when {ENV_CSV} names it")
    a = ap.parse_args()
    shift = a.first_seed - SEEDS[0]
    df = pd.concat([measure(seeds=tuple(s + shift for s in SEEDS)),
                    measure(BREAKDOWN_CASES, tuple(s + shift for s in BREAKDOWN_SEEDS),
                            window=BREAKDOWN_WINDOW)], ignore_index=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(a.out, index=False, float_format="%.10g")
    print(f"wrote {a.out}")
    sys.exit(0)
