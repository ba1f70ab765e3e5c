"""The verification report: the paper's figures reproduced, the cross-checks, the hard cases,
and what accuracy costs in time.

One abstraction: :func:`build_report` is the pipeline plan -> run -> data -> figures -> text ->
document.  Each step is a module of its own: :mod:`.plan` (scales, the runs, the cost model),
:mod:`.data` (tables from the runs, cached under ``DIR/data``), :mod:`.checks` (measurements not
from the runs), :mod:`.figures` (data in, PNG out), :mod:`.text` (every sentence, computed from
the tables) and :mod:`.document` (Markdown and HTML from one list of blocks).  It writes
``DIR/report.md``, ``DIR/report.html`` and ``DIR/fig/*.png``; runs are kept under ``DIR/runs``
and a rerun reuses finished ones; ``DIR/data/figures.json`` lists every figure with its caption
and y labels.
"""
from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ... import theory
from ..._version import __version__
from ...core.trajectory import write_atomic
from ...ensemble import run_tasks, shared_pool
from . import checks, data, figures, friction, ladder, text
from .document import Block, Document
from .plan import (LADDER_LARGE, BETAS_2D, BETAS_3D, GAUSS_R, SCALES, SYSTEMS, WP_RATIO, WP_SIM, WP_TC, Plan, contact_g_plan,
                   distribution_tasks, estimate, estimate_seconds, make_plan, planned_collisions, planned_seconds,
                   planned_total, snapshot_tasks, wp_ratio_plan, wp_simulation_plan, wp_tc_plan)
from .runs import run_distribution_tasks

__all__ = ["build_report", "SCALES", "Plan", "make_plan", "estimate", "estimate_seconds",
           "planned_collisions", "planned_seconds", "planned_total", "Document", "Block"]

COOLING_FIGS = ((2, (2, 3, 4), ("2d_small", "2d_dilute", "2d_large"), BETAS_2D),
                (3, (5, 6, 7), ("3d_medium", "3d_dilute", "3d_large", "3d_dense"), BETAS_3D))


def _versions_line():
    import heyoka
    import numba
    import scipy
    return (f"roughgas {__version__}, numpy {np.__version__}, numba {numba.__version__}, "
            f"scipy {scipy.__version__}, heyoka {heyoka.__version__}, pandas {pd.__version__}")


#: wall seconds of the parts after the ensembles (the table "Wall times" less its first row),
#: measured on this 2-core machine with the cores free: quick 149 s (2026-12-16, a fresh
#: clone), paper 455 s (2026-12-16, f970214), smoke 103 s; they run here, not on a cluster
REST_SECONDS = {"quick": 149.0, "paper": 455.0, "smoke": 103.0}


def plan_message(plan: Plan, jobs=None, executor=None) -> str:
    """The up-front line: runs, predicted collisions and minutes (one pass of the cost model)."""
    where = f"{jobs or os.cpu_count()} processes"
    if executor is not None:
        from ...cluster import workers
        jobs = workers(executor)
        where = f"a dask cluster of {jobs} workers"
    coll, est = estimate(plan.tasks, jobs)
    rest = REST_SECONDS.get(plan.scale, 0.0)
    return (f"report ({plan.scale}): {len(plan.tasks)} simulation runs on {where}; "
            f"about {(est + rest) / 60:.0f} minutes in all if the cores are free: {est / 60:.0f} for the "
            f"ensembles (the theory's collision clock predicts {coll:.3g} collisions) and {rest / 60:.0f} for "
            f"the rest (theory, cross-checks, hard cases, work-precision, figures; measured)")


def _gaussian_section(plan: Plan, cache, doc, image, out):
    """The section "What the Gaussian theory leaves out": tables, one figure of each kind per system."""
    S = plan.S
    doc.h2("What the Gaussian theory leaves out")
    inputs = data.gaussian_inputs(plan)
    curves = data.cached(cache, "gaussian_curves", lambda: data.gaussian_curves(plan), inputs=inputs)
    gaps = data.cached(cache, "gaussian_gaps", lambda: data.gaussian_gap_table(plan), inputs=inputs)
    cum = data.cached(cache, "gaussian_cumulants", lambda: data.gaussian_cumulant_table(plan), inputs=inputs)
    dist = data.cached(cache, "gaussian_distributions", lambda: data.gaussian_distributions(plan),
                       inputs=data.distribution_inputs(plan))
    systems = gaps.drop_duplicates("system")[["system", "dimension", "N", "seeds_ED", "seeds_DSMC"]].copy()
    systems["volume_fraction"] = [S[n][2] for n in systems["system"]]
    left_out = [n for n in SYSTEMS if n not in S["gauss_systems"]]
    doc.p(text.gaussian_intro(systems, left_out, GAUSS_R, S["gauss_betas"], data.LATE_SAMPLES,
                              S["a_tau_max"], data.GAUSS_A_TAU))
    cols = ["system", "r", "beta", "quantity", "A_tau", "theory", "DSMC", "DSMC_se", "ED", "ED_se",
            "DSMC_minus_theory", "DSMC_minus_theory_se", "ED_minus_DSMC", "ED_minus_DSMC_se"]
    doc.table(gaps[cols])
    for s in text.gaussian_gap_sentences(gaps):
        doc.p(s)
    doc.table(cum[["system", "r", "beta", "cumulant", "gaussian", "DSMC", "DSMC_se", "ED", "ED_se",
                   "DSMC_minus_gaussian", "ED_minus_DSMC", "ED_minus_DSMC_se"]])
    for s in text.gaussian_cumulant_sentences(cum):
        doc.p(s)
    for row in systems.itertuples():
        name = row.system
        image(figures.gaussian_tr(out / "fig" / f"gauss_TR_{name}.png", curves, gaps, name),
              text.gaussian_tr_caption(name, row.N, row.seeds_ED, row.seeds_DSMC, GAUSS_R, S["gauss_betas"]))
        image(figures.gaussian_cumulants(out / "fig" / f"gauss_cumulants_{name}.png", curves, name),
              text.gaussian_cumulant_caption(name, row.dimension, GAUSS_R))
        d = dist[dist["system"] == name]
        image(figures.gaussian_distributions(out / "fig" / f"gauss_distributions_{name}.png", dist, name),
              text.gaussian_distribution_caption(name, float(d["A_tau"].median())))


def build_report(scale: str = "quick", out: str | Path = "report", log=print, jobs=None,
                 force: bool = False, progress: bool = False, executor=None) -> Path:
    """Run what the scale plans (reusing kept runs) and write the report into out.  ``executor``:
    a dask.distributed client (``roughgas report --scheduler``, :mod:`roughgas.cluster`) on whose
    workers the simulation runs go, instead of ``jobs`` local processes (one pool for all the
    report's jobs of tasks: :func:`roughgas.ensemble.shared_pool`)."""
    if executor is None:
        with shared_pool(jobs):
            return _build_report(scale, out, log, jobs, force, progress, executor)
    return _build_report(scale, out, log, jobs, force, progress, executor)


def _build_report(scale, out, log, jobs, force, progress, executor) -> Path:
    plan = make_plan(scale, out)
    S, out = plan.S, Path(out)
    (out / "fig").mkdir(parents=True, exist_ok=True)
    cache = out / "data"
    wall0 = time.perf_counter()
    doc = Document()
    timings = {}
    manifest = []

    def image(entry, caption):
        doc.image(f"fig/{entry['file']}", caption)
        manifest.append({**entry, "caption": caption})

    # -- plan and run all simulation ensembles first (in parallel processes) --
    log(plan_message(plan, jobs, executor))
    t0 = time.perf_counter()
    run_distribution_tasks(distribution_tasks(plan), jobs=jobs, force=force,   # seed 1 of the Gaussian section
                           executor=executor)
    run_distribution_tasks(snapshot_tasks(plan), jobs=jobs, force=force, snapshots=True,   # the large 2D system
                           executor=executor)
    ratio_plan = wp_ratio_plan(out, S)   # run with the ensembles: one pool of processes
    run_tasks(plan.tasks + [t for *_, ts, _ in ratio_plan for t in ts], executor, jobs=jobs, force=force,
              progress=progress)
    timings["simulation ensembles"] = time.perf_counter() - t0
    tables = data.ensemble_tables(plan, cache)
    dev = data.cached(cache, "deviations", lambda: data.deviation_table(plan, tables),
                      inputs=data.input_files(t[1] for t in plan.tasks))

    doc.h1("roughgas verification report")
    doc.p(text.intro(scale, f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
                     _versions_line()))
    doc.h2("The systems")
    systems = data.systems_table(plan)
    doc.p(text.systems_paragraph(systems, scale))
    doc.table(systems)

    # -- Fig. 1 --
    t0 = time.perf_counter()
    b, curves1, maxima = data.fig1_data()
    doc.h2("Fig. 1: asymptotic decay prefactors")
    image(figures.fig1(out / "fig" / "fig1.png", b, curves1, maxima), text.fig1_caption(maxima))
    doc.table(maxima)
    timings["Fig. 1"] = time.perf_counter() - t0

    # -- Figs. 2-7: cooling curves in scaled axes --
    spread = 0.0
    cooling = []
    for dim, fig_nos, systems_d, betas in COOLING_FIGS:
        a_grid = np.logspace(-2.5, 3, 120)
        th = []
        for beta in betas:
            c = theory.constants(dim, 0.99, beta)
            cv = data.theory_curves(dim, 0.99, beta, a_grid / c.A)
            spread = max(spread, data.solver_spread(cv))
            th.append((beta, c, a_grid, cv))
        series, drawn = [], []
        for beta in betas:
            c = theory.constants(dim, 0.99, beta)
            for name in systems_d:
                key = (name, 0.99, beta, 0.0)
                if key not in tables:
                    continue
                tab = data.measured(tables[key])
                series.append((name, beta, c.A * tab["tau"].to_numpy(), tab["T_mean"].to_numpy(),
                               tab["R_mean"].to_numpy(), tab["T_sem"].to_numpy(), tab["R_sem"].to_numpy(), c))
                drawn.append(dev[(dev["system"] == name) & (dev["beta"] == beta) & (dev["r"] == 0.99)].iloc[0].to_dict())
        for fig_no, qname in zip(fig_nos, ("T", "R", "ratio")):
            keep = (lambda bt: bt > -1.0) if qname != "T" else (lambda bt: True)
            th_q = [t for t in th if keep(t[0])]
            ser_q = [s for s in series if keep(s[1])]
            ylim = None
            if qname == "ratio":
                ylim = (0.0, 2.0 * max(figures.scaled("ratio", c, c.K, 1.0, dim) for _, c, _, _ in th_q))
            label = figures.QUANTITIES[qname][1][dim]
            entry = figures.cooling(out / "fig" / f"fig{fig_no}.png", fig_no, dim, qname, th_q, ser_q, ylim)
            cooling.append((entry, text.cooling_caption(fig_no, dim, qname, label,
                                                        [d for d in drawn if keep(d["beta"])],
                                                        [t[0] for t in th_q], ylim)))

    # -- Figs. 8-9 (their theory curves count in the solver spread stated with Figs. 2-7) --
    Nm = S["3d_medium"][1]
    a_grid9 = np.logspace(-2.5, 5, 150)
    c8 = theory.constants(3, 0.6, -0.9)
    cv8 = data.theory_curves(3, 0.6, -0.9, a_grid9 / c8.A)
    spread = max(spread, data.solver_spread(cv8))
    t8 = tables[("fig9", 0.6, -0.9, 1e-6)]
    entry8 = figures.fig8(out / "fig" / "fig8.png", c8, a_grid9, cv8,
                          t8[t8["collisions_per_particle_mean"] >= 1.0], data.eq25_line(c8))
    rows9, keys9 = [], [k for k in plan.ensembles if k[0] == "fig9"]
    for key in keys9:
        c = theory.constants(3, key[1], -0.9)
        cv = data.theory_curves(3, key[1], -0.9, a_grid9 / c.A)
        spread = max(spread, data.solver_spread(cv))
        t = tables[key]
        rows9.append((key[1], c, a_grid9, cv, t[t["collisions_per_particle_mean"] >= 1.0]))
    entry9 = figures.fig9(out / "fig" / "fig9.png", rows9)

    doc.h2("Figs. 2-7: cooling at r = 0.99, simulations against the theory")
    doc.p(text.cooling_intro(spread))
    for entry, cap in cooling:
        image(entry, cap)
    doc.h2("Deviation from the theory")
    doc.p(text.deviation_intro())
    doc.table(dev[~dev["system"].str.endswith("fig9")])
    measured = [n for n in text.LARGE_DENSE if n == LADDER_LARGE and any(k[0] == n for k in plan.ensembles)]
    for s in (text.smooth_rough_sentence(dev), text.se_sentence(dev), text.large_systems_sentence(dev, measured)):
        if s:
            doc.p(s)

    doc.h2("Figs. 8-9: the intermediate regime of Eq. (25)")
    image(entry8, text.fig8_caption(c8.alpha, S["fig9_seeds"], Nm))
    image(entry9, text.fig9_caption([k[1] for k in keys9], [k[3] for k in keys9], S["fig9_seeds"], Nm))
    doc.table(dev[dev["system"].str.endswith("fig9")])

    # -- the collision clock --
    panels, cap_panels = [], []
    for name, dim, betas in (("2d_small", 2, BETAS_2D), ("3d_medium", 3, BETAS_3D)):
        lines = []
        for beta in betas:
            key = (name, 0.99, beta, 0.0)
            if key not in tables:
                continue
            t = tables[key]
            coll, T, R = data.clock_curves(dim, 0.99, beta, float(t["collisions_per_particle_mean"].max()))
            lines.append((beta, coll, T, R, t))
        panels.append((name, lines))
        cap_panels.append((name, S[name][1], S[name][3], [ln[0] for ln in lines]))
    doc.h2("The collision clock")
    image(figures.clock(out / "fig" / "clock.png", panels), text.clock_caption(cap_panels))

    # -- g(2a), Enskog, asymptotics --
    t0 = time.perf_counter()
    doc.h2("Pair correlation at contact and the collision rate")
    g_tasks, g_meta = contact_g_plan(out, scale, S.get("g_scale", 1.0))
    run_tasks(g_tasks, executor, jobs=jobs, force=force, progress=progress)
    gt = data.cached(cache, "contact_g", lambda: data.contact_g_table(g_meta),
                     inputs=data.input_files(t[1] for t in g_tasks))
    doc.p(text.g_paragraph(gt))
    doc.table(gt)
    timings["g(2a) table"] = time.perf_counter() - t0
    doc.h2("Late-time ratio T/R and decay prefactor F")
    doc.table(data.cached(cache, "asymptotic", lambda: data.asymptotic_table(plan, tables),
                          inputs=data.input_files(t[1] for t in plan.tasks)))

    # -- what the Gaussian theory leaves out: theory, DSMC and ED side by side --
    t0 = time.perf_counter()
    _gaussian_section(plan, cache, doc, image, out)
    timings["Gaussian section (tables, figures)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ladder_table = ladder.section(plan, cache, doc, image, out)
    timings["the ladder (tables, figures)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    friction.section(plan, cache, doc, image, out)
    timings["Coulomb friction (DSMC ensembles, tables, figures)"] = time.perf_counter() - t0

    # -- cross-checks --
    t0 = time.perf_counter()
    doc.h2("Cross-checks")
    cross = checks.crosscheck_table(S["crosscheck_collisions"])
    doc.table(cross)
    doc.table(checks.solver_table())
    mc = checks.mc_constants_table(S["mc_samples"])
    doc.p(text.mc_paragraph(mc))
    doc.table(mc)
    timings["cross-checks"] = time.perf_counter() - t0

    # -- hard cases --
    t0 = time.perf_counter()
    hc = checks.hard_case_table(scale)
    doc.h2("Hard cases")
    doc.table(hc[["case", "measured", "tolerance", "passed", "seconds", "what"]])
    for _, r in hc.iterrows():
        doc.p(f"{r.case}: {r.note}")
    timings["hard cases"] = time.perf_counter() - t0

    # -- work-precision --
    t0 = time.perf_counter()
    doc.h2("What accuracy costs in time")
    wp = checks.work_precision_theory(S["wp_tolerances"], S["wp_repeats"])
    image(figures.wp_theory(out / "fig" / "wp_theory.png", wp, S["wp_repeats"]),
          text.wp_theory_caption(S["wp_tolerances"], S["wp_repeats"]))
    doc.table(wp)
    wp_plan = wp_simulation_plan(out, S)
    for _, _, ts, _ in wp_plan:
        run_tasks(ts, executor, jobs=jobs, force=force, progress=progress)
    sim = data.cached(cache, "wp_simulation", lambda: data.wp_simulation_table(wp_plan),
                      inputs=data.input_files(t[1] for _, _, ts, _ in wp_plan for t in ts))
    image(figures.wp_simulation(out / "fig" / "wp_simulation.png", sim), text.wp_simulation_caption(WP_SIM))
    doc.table(sim)
    wpr = data.cached(cache, "wp_ratio", lambda: data.wp_ratio_table(ratio_plan),
                      inputs=data.input_files(t[1] for *_, ts, _ in ratio_plan for t in ts))
    image(figures.wp_ratio(out / "fig" / "wp_ratio.png", wpr), text.wp_ratio_caption(WP_RATIO))
    doc.table(wpr)
    doc.p(text.wp_ratio_sentence(wpr))
    tc_plan = wp_tc_plan(out, S)
    outcomes = {}
    for tc, ts, _ in tc_plan:
        try:
            run_tasks(ts, executor, jobs=jobs, force=force, progress=progress)
            outcomes[tc] = "completed"
        except Exception as e:  # noqa: BLE001 -- collapse without t_c is a result, not a crash
            outcomes[tc] = type(e).__name__
    tcw = data.cached(cache, "wp_tc", lambda: data.wp_tc_table(tc_plan, outcomes),
                      inputs=data.input_files(t[1] for _, ts, _ in tc_plan for t in ts), params=outcomes)
    image(figures.wp_tc(out / "fig" / "wp_tc.png", tcw), text.wp_tc_caption(WP_TC, tcw))
    doc.table(tcw)
    timings["work-precision"] = time.perf_counter() - t0

    # -- discussion --
    doc.h2("Discussion")
    for para in text.discussion(dev, gt, hc, wp, sim, cross, mc, ladder_table):
        doc.p(para)
    timings["total"] = time.perf_counter() - wall0
    doc.h2("Wall times")
    doc.table(pd.DataFrame([dict(part=k, seconds=v) for k, v in timings.items()]))
    write_atomic(cache / "figures.json", json.dumps(manifest, indent=1))
    (out / "report.md").write_text(doc.markdown())
    (out / "report.html").write_text(doc.html())
    log(f"wrote {out / 'report.md'} and {out / 'report.html'} in {timings['total']:.0f} s")
    return out / "report.md"
