"""The report builds end to end (on the tiny 'smoke' scale) with every section and figure, every
figure has a y label and a caption that says what it shows, and the numbers in the text are those
of the tables they are computed from.  One smoke build serves every test of this module."""
import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from roughgas.verification.report import SCALES, build_report
from roughgas.verification.report.text import LARGE_DENSE, Z_FLAG

SECTIONS = ["The systems", "Fig. 1", "Figs. 2-7", "Deviation from the theory", "Figs. 8-9",
            "The collision clock", "Pair correlation at contact", "Late-time ratio", "What the Gaussian theory leaves out",
            "The ladder", "Coulomb friction", "Cross-checks",
            "Hard cases", "What accuracy costs in time", "Discussion", "Wall times"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    md = build_report("smoke", out, log=lambda m: None)
    return out, md.read_text()


def _paragraph(text, start):
    hits = [p for p in text.split("\n") if p.startswith(start)]
    assert len(hits) >= 1, start
    return hits[0]


def test_report_builds_with_every_section(report):
    out, text = report
    for s in SECTIONS:
        assert f"## {s}" in text, s
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(images) >= 13
    for img in images:
        assert (out / img).stat().st_size > 1000, img
    html = (out / "report.html").read_text()
    assert html.count("<img") == len(images) and "<table>" in html
    # the cross-check rows report no mismatch
    assert "| fast vs reference, event for event |" in text and "| none |" in text


def test_every_figure_has_y_labels_and_a_caption_that_says_what_it_shows(report):
    out, text = report
    manifest = json.loads((out / "data" / "figures.json").read_text())
    images = re.findall(r"!\[([^\]]*)\]\(fig/([^)]+)\)", text)
    assert sorted(f for _, f in images) == sorted(e["file"] for e in manifest)
    for e in manifest:
        assert e["ylabels"] and all(lab.strip() for lab in e["ylabels"]), e["file"]
        cap = e["caption"]
        assert not re.fullmatch(r"\s*Figs?\.\s*\d+\s*\.?\s*", cap), e["file"]
        assert "(y)" in cap or "(y," in cap, (e["file"], cap)   # says what the y axis shows
        assert e["nonpositive_on_log"] == 0, e["file"]           # no zero drawn at a log floor
    caps = {e["file"]: e["caption"] for e in manifest}
    for n in range(2, 8):   # Figs. 2-7 name the systems, N and seeds drawn
        cap = caps[f"fig{n}.png"]
        assert re.search(r"N = \d+, \d+ seeds?", cap) and "r = 0.99" in cap, cap
    assert "Linear y axis" in caps["fig4.png"] and "Linear y axis" in caps["fig7.png"]


def test_the_smooth_sentence_is_computed_over_every_row_it_speaks_of(report):
    out, text = report
    dev = pd.read_csv(out / "data" / "deviations.csv")
    smooth = dev[dev["beta"] <= -0.9]
    assert smooth["system"].str.endswith("fig9").any()     # the Fig. 9 rows are included
    m = re.search(r"to within ([0-9.]+)% for smooth and nearly smooth particles \(beta <= -0\.9; all "
                  r"(\d+) such ensembles", text)
    assert m, "smooth sentence missing"
    assert float(m.group(1)) == round(100 * smooth["T_dev_early"].max(), 1)
    assert int(m.group(2)) == smooth["T_dev_early"].notna().sum()
    rough = dev[(dev["beta"] > -0.9) & ~dev["system"].isin(LARGE_DENSE)]
    m = re.search(r"to within ([0-9.]+)% for rough ones", text)
    assert float(m.group(1)) == round(100 * rough["T_dev_early"].max(), 1)


def test_standard_errors_and_departures_are_those_of_the_table(report):
    out, text = report
    dev = pd.read_csv(out / "data" / "deviations.csv")
    z = dev[["T_dev_over_SE_early_min", "T_dev_over_SE_early_max"]].abs().max(axis=1)
    flagged = dev[z > Z_FLAG]
    para = _paragraph(text, "In standard errors")
    if len(flagged):
        m = re.search(r"in (\d+) of (\d+) ensembles", para)
        assert (int(m.group(1)), int(m.group(2))) == (len(flagged), len(dev))
        for r in flagged.itertuples():
            assert f"{r.system} at beta = {r.beta:g}" in para
            assert f"{r.T_dev_over_SE_early_max:.1f}" in para
    else:
        assert "no ensemble's T lies more than" in para
    large = dev[dev["system"].isin(LARGE_DENSE)]
    para = _paragraph(text, "Departure of T from the theory by more than 10%")
    m = re.search(r"(\d+) of (\d+) ensembles depart", para)
    assert (int(m.group(1)), int(m.group(2))) == (large["departs_at_A_tau"].notna().sum(), len(large))


def test_the_systems_table_states_N_density_and_seeds(report):
    _, text = report
    S = SCALES["smoke"]
    for name in ("2d_small", "2d_dilute", "2d_large", "3d_medium"):
        dim, N, rho, seeds, _ = S[name]
        paper_N = SCALES["paper"][name][1]
        assert re.search(rf"\| {name} \| {dim} \| {N} \| {paper_N} \| {rho:g} \| {seeds} \|", text), name
    # the paper's systems this scale leaves out are there too, with the paper's N
    for name in ("3d_dilute", "3d_large", "3d_dense"):
        dim, paper_N = SCALES["paper"][name][0], SCALES["paper"][name][1]
        assert re.search(rf"\| {name} \| {dim} \| not run \| {paper_N} \|", text), name
    assert f"3d_large (N = {SCALES['paper']['3d_large'][1]} in the paper)" in text


def test_claims_about_checks_are_measured_in_this_report(report):
    _, text = report
    assert "energy ledger" not in text and "1e-10)" not in text
    m = re.search(r"largest \|MC - exact\| is ([0-9.]+) standard errors", text)
    assert m and float(m.group(1)) < 4.5          # the Monte Carlo ran and agrees with A, B, C
    rows = re.findall(r"^\| [23] \| [0-9.]+ \| -?[0-9.]+ \| [ABC] \| .*\| (-?[0-9.e+-]+) \| \d+ \| [0-9.e+-]+ \|$",
                      text, flags=re.M)
    assert len(rows) == 12 and max(abs(float(x)) for x in rows) == pytest.approx(float(m.group(1)), abs=0.06)
    m = re.search(r"from the exact solution, in T or R, is ([0-9.e+-]+)\.", text)
    assert m and 0 < float(m.group(1)) < 1e-6 and math.isfinite(float(m.group(1)))


def _pct(x):
    return f"{100 * x:.1f}%"


def test_the_gaussian_gaps_in_the_text_are_those_of_the_table(report):
    out, text = report
    gaps = pd.read_csv(out / "data" / "gaussian_gaps.csv")
    S = SCALES["smoke"]
    assert set(gaps["system"]) == set(S["gauss_systems"])
    assert (gaps["seeds_DSMC"] == S["gauss_dsmc_seeds"]).all()
    starts = {"T": "T at A tau", "R": "R at A tau", "T/R late": "The late-time T/R against K",
              "F late": "The late-time decay prefactor F"}
    for q, start in starts.items():
        d = gaps[gaps["quantity"] == q]
        para = _paragraph(text, start)
        for col in ("DSMC_minus_theory", "ED_minus_DSMC"):
            lo, hi = _pct(d[col].min()), _pct(d[col].max())
            assert f"lies between {lo} and {hi}" in para, (q, col, para)
            i = d[col].abs().idxmax()
            assert f"largest {_pct(d.loc[i, col])} +- {_pct(d.loc[i, col + '_se'])}" in para
        n_ng = int((d["DSMC_minus_theory_z"].abs() > Z_FLAG).sum())
        n_co = int((d["ED_minus_DSMC_z"].abs() > Z_FLAG).sum())
        assert re.findall(r"in (\d+) of (\d+) cases", para) == [(str(n_ng), str(len(d))), (str(n_co), str(len(d)))]
    # the standard errors are over seeds: DSMC - theory carries the DSMC error alone
    np.testing.assert_allclose(gaps["DSMC_minus_theory_se"], gaps["DSMC_se"] / gaps["theory"].abs(), rtol=1e-12)


def test_the_cumulants_in_the_text_are_those_of_the_table(report):
    out, text = report
    cum = pd.read_csv(out / "data" / "gaussian_cumulants.csv")
    assert set(cum[cum["dimension"] == 3]["cumulant"]) == {"a20", "a02", "a11", "vw_alignment"}
    assert set(cum[cum["dimension"] == 2]["cumulant"]) == {"a20", "a02", "a11"}
    for q, d in cum.groupby("cumulant"):
        para = _paragraph(text, f"Late-time {q} ")
        assert (f"lies between {d['DSMC_minus_gaussian'].min():.4f} and {d['DSMC_minus_gaussian'].max():.4f}"
                in para), para
        n = int((d["DSMC_minus_gaussian_z"].abs() > Z_FLAG).sum())
        assert f"from zero in {n} of {len(d)} cases" in para


def test_the_distributions_are_normalised_and_drawn_against_the_maxwellian(report):
    out, text = report
    dist = pd.read_csv(out / "data" / "gaussian_distributions.csv")
    assert set(dist["engine"]) == {"ED", "DSMC"} and set(dist["quantity"]) == {"v", "omega"}
    for _, d in dist.groupby(["system", "r", "beta", "engine", "quantity"]):
        dx = np.diff(d["x"].to_numpy())
        assert np.allclose(dx, dx[0]) and float((d["density"] * dx[0]).sum()) == pytest.approx(1.0, abs=1e-9)
        assert float((d["maxwellian"] * dx[0]).sum()) == pytest.approx(1.0, abs=2e-3)
    for name in SCALES["smoke"]["gauss_systems"]:
        for kind in ("TR", "cumulants", "distributions"):
            assert f"(fig/gauss_{kind}_{name}.png)" in text


def test_the_work_precision_of_T_over_R_is_that_of_its_table(report):
    out, text = report
    wpr = pd.read_csv(out / "data" / "wp_ratio.csv")
    assert set(wpr["engine"]) == {"ED", "DSMC"} and (wpr["cpu_seconds"] > 0).all()
    target = wpr.groupby("engine")["rel_standard_error"].min().max()
    para = _paragraph(text, "For a relative standard error of the late-time T/R")
    assert f"of {target:.3g} (the smallest" in para
    for eng, word in (("ED", "the event-driven engine needed"), ("DSMC", "and DSMC")):
        c = wpr[(wpr["engine"] == eng) & (wpr["rel_standard_error"] <= target)]["cpu_seconds"].min()
        assert f"{word} {c:.3g}" in para
