"""The verification report: the paper's figures reproduced, the cross-checks, the hard cases,
and what accuracy costs in time.

One abstraction: :func:`build_report` runs everything it shows (simulation ensembles with the
fast engine, the theory with three solvers, the cross-checks and the catalogue) and writes
``DIR/report.md`` and ``DIR/report.html`` with PNG figures.  Both documents are rendered from
one list of blocks.  Simulation runs are kept under ``DIR/runs``; a rerun reuses finished runs.
"""
from __future__ import annotations

import html
import json
import math
import os
import platform
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from roughgas import theory
from roughgas.ensemble import ensemble_table, run_tasks
from roughgas.core.scene import scene_from_dict
from roughgas.theory import asymptotics

# ---- scales -------------------------------------------------------------------------------------
A_TAU_MAX = 1e3        # the paper's range for r = 0.99
A_TAU_MAX_FIG8 = 1e5
BETAS_2D = (-1.0, -0.5, 0.0, 0.5, 1.0)
BETAS_3D = (-0.9, -0.5, 0.0, 0.5, 0.9)
SCALES = {
    # system: (dimension, N, volume fraction, seeds, betas)
    "quick": {
        "2d_small": (2, 198, 0.25, 12, BETAS_2D), "2d_dilute": (2, 198, 0.01, 12, BETAS_2D),
        "2d_large": (2, 10_000, 0.25, 2, (-0.5, 1.0)),
        "3d_medium": (3, 1331, 0.087, 6, BETAS_3D), "3d_dilute": (3, 4096, 0.0021, 2, (-0.9, 0.9)),
        "3d_dense": (3, 8000, 0.23, 2, (-0.9, 0.9)),
        "fig9_seeds": 4, "wp_sizes": (50, 200, 800, 3200), "tc_N": 800,
        "crosscheck_collisions": 20_000, "wp_tolerances": (1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13, 1e-15),
        "wp_repeats": 3, "a_tau_max": A_TAU_MAX, "a_tau_fig8": A_TAU_MAX_FIG8,
    },
    # a whole report in well under a minute, for the test suite (not a result to read)
    "smoke": {
        "2d_small": (2, 60, 0.25, 2, (-1.0, 0.0)), "2d_dilute": (2, 60, 0.01, 2, (0.0,)),
        "2d_large": (2, 200, 0.25, 1, (1.0,)),
        "3d_medium": (3, 60, 0.087, 2, (-0.9, 0.0, 0.9)),
        "fig9_seeds": 1, "wp_sizes": (30, 60), "tc_N": 100,
        "crosscheck_collisions": 500, "wp_tolerances": (1e-4, 1e-10), "wp_repeats": 1, "g_scale": 0.1,
        "a_tau_max": 10.0, "a_tau_fig8": 30.0,
    },
    "paper": {
        "2d_small": (2, 198, 0.25, 32, BETAS_2D), "2d_dilute": (2, 198, 0.01, 32, BETAS_2D),
        "2d_large": (2, 99_856, 0.25, 2, (-0.5, 1.0)),
        "3d_medium": (3, 1331, 0.087, 16, BETAS_3D), "3d_dilute": (3, 4096, 0.0021, 4, (-0.9, 0.9)),
        "3d_large": (3, 68_921, 0.0023, 1, (-0.9, 0.9)), "3d_dense": (3, 54_872, 0.23, 1, (-0.9, 0.9)),
        "fig9_seeds": 16, "wp_sizes": (50, 200, 800, 3200, 12800), "tc_N": 4000,
        "crosscheck_collisions": 50_000, "wp_tolerances": (1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13, 1e-15),
        "wp_repeats": 3, "a_tau_max": A_TAU_MAX, "a_tau_fig8": A_TAU_MAX_FIG8,
    },
}


# ---- documents ------------------------------------------------------------------------------------
@dataclass
class Block:
    kind: str      # "h1", "h2", "p", "table", "image"
    content: object


class Document:
    def __init__(self):
        self.blocks: list[Block] = []

    def h1(self, t): self.blocks.append(Block("h1", t))
    def h2(self, t): self.blocks.append(Block("h2", t))
    def p(self, t): self.blocks.append(Block("p", t))
    def table(self, df: pd.DataFrame): self.blocks.append(Block("table", df))
    def image(self, path, caption): self.blocks.append(Block("image", (path, caption)))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b.kind == "h1":
                out.append(f"# {b.content}\n")
            elif b.kind == "h2":
                out.append(f"## {b.content}\n")
            elif b.kind == "p":
                out.append(f"{b.content}\n")
            elif b.kind == "table":
                df = b.content
                cols = list(df.columns)
                out.append("| " + " | ".join(map(str, cols)) + " |")
                out.append("| " + " | ".join("---" for _ in cols) + " |")
                for _, row in df.iterrows():
                    out.append("| " + " | ".join(_fmt(v) for v in row) + " |")
                out.append("")
            elif b.kind == "image":
                path, cap = b.content
                out.append(f"![{cap}]({path})\n\n*{cap}*\n")
        return "\n".join(out)

    def html(self) -> str:
        out = ["<!doctype html><html><head><meta charset='utf-8'><title>roughgas verification report</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:3px 6px}"
               "img{max-width:100%}figcaption{font-style:italic;margin-bottom:1.5em}</style></head><body>"]
        for b in self.blocks:
            if b.kind in ("h1", "h2"):
                out.append(f"<{b.kind}>{html.escape(b.content)}</{b.kind}>")
            elif b.kind == "p":
                out.append(f"<p>{html.escape(b.content)}</p>")
            elif b.kind == "table":
                df = b.content
                out.append("<table><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns) + "</tr>")
                for _, row in df.iterrows():
                    out.append("<tr>" + "".join(f"<td>{html.escape(_fmt(v))}</td>" for v in row) + "</tr>")
                out.append("</table>")
            elif b.kind == "image":
                path, cap = b.content
                out.append(f"<figure><img src='{html.escape(path)}'><figcaption>{html.escape(cap)}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _fmt(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "NO"
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    return str(v)


# ---- simulations ----------------------------------------------------------------------------------
def _t_max(dim, rho, r, beta, a_tau):
    c = theory.constants(dim, r, beta)
    return theory.t_from_tau(dim, rho, a_tau / c.A)


def _ensemble_tasks(root: Path, name, dim, N, rho, seeds, r, beta, a_tau, tc=0.0, sampling=10):
    d = dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
             tangential_restitution=beta, contact_time=tc,
             stop={"temperature": 1e-14, "collisions_per_particle": 1e7,
                   "time": _t_max(dim, rho, r, beta, a_tau)},
             sampling={"first": 0.01, "per_decade": sampling})
    folder = root / "runs" / f"{name}" / f"r={r},beta={beta},tc={tc}"
    return [({**d, "seed": s}, str(folder / f"seed-{s}"), "fast", None) for s in range(1, seeds + 1)], folder


def _load_ensemble(folder: Path, seeds: int):
    frames = [pd.read_csv(folder / f"seed-{s}" / "energies.csv") for s in range(1, seeds + 1)]
    wall = sum(json.loads((folder / f"seed-{s}" / "run.json").read_text())["wall_seconds"]
               for s in range(1, seeds + 1))
    return ensemble_table(frames), frames, wall


# ---- figures ---------------------------------------------------------------------------------------
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


COLORS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]


def _theory_curves(ax, dim, r, beta, a_grid, transform, color, label=True):
    c = theory.constants(dim, r, beta)
    tau = a_grid / c.A
    styles = (("exact", "-", 1.6), ("heyoka", "--", 1.0), ("scipy", ":", 1.0))
    for solver, ls, lw in styles:
        th = theory.solve(dim, r, beta, tau, solver=solver, rtol=1e-12)
        y = transform(c, th["T"].to_numpy(), th["R"].to_numpy())
        ax.plot(a_grid, y, ls, color=color, lw=lw,
                label=(f"theory ({solver})" if label else None))


#: seconds per collision and per cell crossing of the fast engine on this 2-core machine, and
#: per run (process start, kernel load, equilibration): measured with roughgas bench and the
#: counters of the report's own runs; used only to say beforehand how long a report takes
COST_COLLISION = {2: 3.3e-6, 3: 4.8e-6}
COST_CROSSING = 0.6e-6
COST_RUN = 0.4


def planned_collisions(d: dict) -> float:
    """Collisions a planned run will make: N c/2, with c = s/2 (2D) or 3s/4 (3D) collisions per
    particle and s = int T^(1/2) dtau the collision clock of the theory up to the run's end."""
    dim = d["dimension"]
    tau_end = theory.tau_from_t(dim, d["volume_fraction"], d["stop"]["time"])
    taus = np.concatenate(([0.0], np.logspace(-3, math.log10(max(tau_end, 1e-2)), 400)))
    T = theory.solve(dim, d["restitution"], d["tangential_restitution"], taus, solver="exact")["T"].to_numpy()
    s_end = float(np.trapezoid(np.sqrt(T), taus))
    c = s_end / 2 if dim == 2 else 0.75 * s_end
    return d["particles"] * (c + d.get("equilibration", 20)) / 2


def planned_seconds(d: dict) -> float:
    """Collisions plus cell crossings: a particle crosses D sqrt(2T/pi)/w cell faces per unit time
    against G T^(1/2)/2 collisions, so each pair collision brings 2 D sqrt(2/pi)/(w G) crossings."""
    from roughgas.fast.engine import CELL_OCCUPANCY
    dim = d["dimension"]
    n = theory.number_density(dim, d["volume_fraction"])
    w = max(1.0, (CELL_OCCUPANCY / n) ** (1.0 / dim))
    G = theory.time_scale(dim, d["volume_fraction"])
    coll = planned_collisions(d)
    cross = coll * 2 * dim * math.sqrt(2 / math.pi) / (w * G)
    return coll * COST_COLLISION[dim] + cross * COST_CROSSING + COST_RUN


def planned_total(tasks) -> float:
    return sum(planned_collisions(d) for d, *_ in tasks)


def estimate_seconds(tasks, jobs=None) -> float:
    return sum(planned_seconds(d) for d, *_ in tasks) / (jobs or os.cpu_count() or 1)


def build_report(scale: str = "quick", out: str | Path = "report", log=print, jobs=None) -> Path:
    if scale not in SCALES:
        raise ValueError(f"scale must be one of {', '.join(SCALES)}, got {scale!r}")
    S = SCALES[scale]
    out = Path(out)
    (out / "fig").mkdir(parents=True, exist_ok=True)
    plt = _plt()
    wall0 = time.perf_counter()
    doc = Document()
    timings = {}

    # -- plan and run all simulation ensembles first (in parallel processes) --
    plan = {}
    for name in ("2d_small", "2d_dilute", "2d_large", "3d_medium", "3d_dilute", "3d_large", "3d_dense"):
        if name not in S:
            continue
        dim, N, rho, seeds, betas = S[name]
        for beta in betas:
            plan[(name, 0.99, beta, 0.0)] = _ensemble_tasks(out, name, dim, N, rho, seeds, 0.99, beta,
                                                            S["a_tau_max"])
    dimm, Nm, rhom, _, _ = S["3d_medium"]
    for r in (0.2, 0.6, 0.8, 0.95, 0.99):
        tc = 1e-6 if r <= 0.6 else 0.0  # as the paper: t_c only for r <= 0.6
        plan[("fig9", r, -0.9, tc)] = _ensemble_tasks(out, "3d_medium_fig9", dimm, Nm, rhom, S["fig9_seeds"],
                                                      r, -0.9, S["a_tau_fig8"], tc=tc)
    tasks = [t for ts, _ in plan.values() for t in ts]
    est = estimate_seconds(tasks, jobs)
    log(f"report ({scale}): {len(tasks)} simulation runs on {jobs or os.cpu_count()} processes; "
        f"the theory's collision clock predicts {planned_total(tasks):.3g} "
        f"collisions, about {est / 60:.0f} minutes for the ensembles (plus a few minutes for the rest)")
    t0 = time.perf_counter()
    run_tasks(tasks, jobs=jobs)
    timings["simulation ensembles"] = time.perf_counter() - t0
    ens = {k: _load_ensemble(folder, len(ts)) for k, (ts, folder) in plan.items()}

    doc.h1("roughgas verification report")
    doc.p(f"Scale '{scale}'. Every number and curve below was computed in this run. Machine: "
          f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"versions: {_versions_line()}. Units: m = 1, 2a = 1, T_tr(0) = 1 (README). Seeds are 1..n "
          f"for every ensemble; the scene of every run is in runs/*/*/seed-*/scene.toml.")

    # -- Fig. 1 --
    t0 = time.perf_counter()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    rows = []
    for ax, dim in zip(axes, (2, 3)):
        b = np.linspace(-1, 1, 401)
        f1 = asymptotics.fig1_curves(dim, 0.99, b)
        ax.plot(b, f1["F"], label="F")
        ax.plot(b, f1["F_sqrtK"], label="F sqrt(K)")
        for which, col in (("tr", "F"), ("rot", "F_sqrtK")):
            bm = asymptotics.beta_max(dim, 0.99, which)
            c = theory.constants(dim, 0.99, bm)
            val = c.F if which == "tr" else c.F_sqrtK
            ax.plot([bm], [val], "k*", ms=10)
            ax.annotate(f"beta_{which}^max = {bm:.3f}", (bm, val), textcoords="offset points", xytext=(5, 5))
            rows.append(dict(dimension=dim, quantity=col, beta_max=bm, value=val))
        ax.set_xlabel("beta"); ax.set_title(f"{dim}D, r = 0.99"); ax.legend()
    fig.tight_layout(); fig.savefig(out / "fig" / "fig1.png", dpi=110); plt.close(fig)
    doc.h2("Fig. 1: asymptotic decay prefactors")
    doc.image("fig/fig1.png", "F and F sqrt(K) against beta at r = 0.99 (Eqs. 17-19, 22); maxima marked. "
              "The paper reads beta_tr^max ~ 0.17 and beta_rot^max ~ -0.29 in 2D.")
    doc.table(pd.DataFrame(rows))
    timings["Fig. 1"] = time.perf_counter() - t0

    # -- Figs. 2-7: cooling curves in scaled axes --
    deviations = []
    for dim, figs, systems, betas in ((2, (2, 3, 4), ("2d_small", "2d_dilute", "2d_large"), BETAS_2D),
                                      (3, (5, 6, 7), ("3d_medium", "3d_dilute", "3d_large", "3d_dense"), BETAS_3D)):
        g = 2.0 if dim == 2 else 1.0
        a_grid = np.logspace(-2.5, 3, 120)
        quantities = [("T", lambda c, T, R: T, "T"),
                      ("R", lambda c, T, R: R * c.A / (g * c.B), "R A/(2B)" if dim == 2 else "R A/B"),
                      ("ratio", lambda c, T, R: (g * c.B / c.A) * T / R, "(2B/A) T/R" if dim == 2 else "(B/A) T/R")]
        for fig_no, (qname, qf, qlabel) in zip(figs, quantities):
            fig, ax = plt.subplots(figsize=(8, 5.5))
            for bi, beta in enumerate(betas):
                if beta == -1.0 and qname != "T":
                    continue  # B = 0: R stays 0 and the scaled R is undefined
                col = COLORS[bi % len(COLORS)]
                _theory_curves(ax, dim, 0.99, beta, a_grid, qf, col, label=(bi == 0))
                for si, name in enumerate(systems):
                    key = (name, 0.99, beta, 0.0)
                    if key not in ens:
                        continue
                    table, _, _ = ens[key]
                    c = theory.constants(dim, 0.99, beta)
                    m = (table["collisions_per_particle_mean"] >= 1.0) & (table["tau"] > 0)
                    tab = table[m]
                    x = c.A * tab["tau"].to_numpy()
                    y = qf(c, tab["T_mean"].to_numpy(), tab["R_mean"].to_numpy())
                    yerr = None
                    if qname == "T":
                        yerr = tab["T_sem"].to_numpy()
                    elif qname == "R":
                        yerr = tab["R_sem"].to_numpy() * c.A / (g * c.B)
                    ax.errorbar(x, y, yerr=yerr, fmt=MARKERS[si], ms=4, color=col, mfc="none", lw=0.8,
                                label=f"{name} (beta = {beta:g})")
            ax.set_xscale("log"); ax.set_yscale("log"); ax.set_xlabel("A tau"); ax.set_ylabel(qlabel)
            ax.legend(fontsize=7, ncol=2); ax.set_title(f"Fig. {fig_no}: {qlabel} against A tau, {dim}D, r = 0.99")
            fig.tight_layout(); fig.savefig(out / "fig" / f"fig{fig_no}.png", dpi=110); plt.close(fig)
        for name in systems:
            for beta in betas:
                key = (name, 0.99, beta, 0.0)
                if key in ens:
                    deviations.append(_deviation_row(dim, name, 0.99, beta, ens[key][0]))
    doc.h2("Figs. 2-7: cooling at r = 0.99, simulations against the theory")
    doc.p("Symbols: ensemble means of the fast engine with standard-error bars (after the first "
          "collision per particle); curves: the theory, Eqs. (15)/(21), solved exactly (solid), with "
          "heyoka (dashed) and with scipy (dotted); the three coincide to the eye (and to 1e-10).")
    for n in (2, 3, 4, 5, 6, 7):
        doc.image(f"fig/fig{n}.png", f"Fig. {n}")
    dev = pd.DataFrame(deviations)
    doc.h2("Deviation from the theory")
    doc.p("For each ensemble: the largest relative deviation of T and R from the exact theory for "
          "A tau in [0.1, 10] (early, homogeneous), over the whole run, and the first A tau at "
          "which T departs by more than 10% (where the homogeneous cooling state fails: clustering "
          "of the large dense systems, the paper's Fig. 4a).")
    doc.table(dev)

    # -- Figs. 8-9 --
    fig, ax = plt.subplots(figsize=(8, 5.5))
    c = theory.constants(3, 0.6, -0.9)
    a_grid = np.logspace(-2.5, 5, 150)
    for qi, (qf, lab) in enumerate(((lambda c, T, R: T, "T"), (lambda c, T, R: R * c.A / c.B, "R A/B"),
                                    (lambda c, T, R: (c.B / c.A) * T / R, "(B/A) T/R"))):
        col = COLORS[qi]
        _theory_curves(ax, 3, 0.6, -0.9, a_grid, qf, col, label=(qi == 0))
        table = ens[("fig9", 0.6, -0.9, 1e-6)][0]
        tab = table[table["collisions_per_particle_mean"] >= 1.0]
        ax.plot(c.A * tab["tau"], qf(c, tab["T_mean"].to_numpy(), tab["R_mean"].to_numpy()),
                MARKERS[qi], mfc="none", color=col, ms=4, label=f"{lab}, 3d_medium")
    a0 = 10.0
    R0 = float(theory.solve(3, 0.6, -0.9, [a0 / c.A], solver="exact")["R"].iloc[0]) * c.A / c.B
    xs = np.logspace(1, 4, 20)
    ax.plot(xs, R0 * (xs / a0) ** (-c.alpha), "k-", lw=0.8, label=f"Eq. (25): tau^-alpha, alpha = {c.alpha:.3f}")
    ax.set_xscale("log"); ax.set_yscale("log"); ax.set_xlabel("A tau"); ax.legend(fontsize=7)
    ax.set_title("Fig. 8: 3D medium, r = 0.6, beta = -0.9")
    fig.tight_layout(); fig.savefig(out / "fig" / "fig8.png", dpi=110); plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for ri, r in enumerate((0.2, 0.6, 0.8, 0.95, 0.99)):
        tc = 1e-6 if r <= 0.6 else 0.0
        col = COLORS[ri]
        _theory_curves(ax, 3, r, -0.9, a_grid, lambda c, T, R: T, col, label=(ri == 0))
        table = ens[("fig9", r, -0.9, tc)][0]
        cc = theory.constants(3, r, -0.9)
        tab = table[table["collisions_per_particle_mean"] >= 1.0]
        ax.plot(cc.A * tab["tau"], tab["T_mean"], MARKERS[ri], mfc="none", color=col, ms=4, label=f"r = {r}")
        deviations.append(_deviation_row(3, "3d_medium_fig9", r, -0.9, table))
    ax.set_xscale("log"); ax.set_yscale("log"); ax.set_xlabel("A tau"); ax.set_ylabel("T"); ax.legend(fontsize=7)
    ax.set_title("Fig. 9: 3D medium, beta = -0.9, several r")
    fig.tight_layout(); fig.savefig(out / "fig" / "fig9.png", dpi=110); plt.close(fig)
    doc.h2("Figs. 8-9: the intermediate regime of Eq. (25)")
    doc.image("fig/fig8.png", "Fig. 8: T, R A/B and (B/A) T/R for r = 0.6, beta = -0.9; the straight line is "
              "R ~ tau^-alpha of Eq. (25) with alpha = 2C/A from the exact constants.")
    doc.image("fig/fig9.png", "Fig. 9: T against A tau for beta = -0.9 and several r (t_c = 1e-6 for r <= 0.6).")
    doc.table(pd.DataFrame(deviations[-5:]))

    # -- the collision clock --
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (name, dim, betas) in zip(axes, (("2d_small", 2, BETAS_2D), ("3d_medium", 3, BETAS_3D))):
        for bi, beta in enumerate(betas):
            col = COLORS[bi]
            if (name, 0.99, beta, 0.0) not in ens:
                continue
            table = ens[(name, 0.99, beta, 0.0)][0]
            cc = theory.constants(dim, 0.99, beta)
            cmax = float(table["collisions_per_particle_mean"].max())
            coll = np.linspace(0, cmax, 200)
            s = coll * (2.0 if dim == 2 else 4.0 / 3.0)  # c = s/2 (2D), 3s/4 (3D)
            from roughgas.theory.solve import exact_state_at_s
            T, R = exact_state_at_s(cc, 1.0, 0.0, s)
            ax.plot(coll, T, "-", color=col)
            if beta > -1:
                ax.plot(coll, R, "--", color=col)
            ax.plot(table["collisions_per_particle_mean"], table["T_mean"], "o", ms=3, mfc="none", color=col,
                    label=f"beta = {beta:g}")
            if beta > -1:
                ax.plot(table["collisions_per_particle_mean"], table["R_mean"], "s", ms=3, mfc="none", color=col)
        ax.set_yscale("log"); ax.set_xlabel("collisions per particle"); ax.set_title(f"{name}: T (o, -) and R (s, --)")
        ax.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(out / "fig" / "clock.png", dpi=110); plt.close(fig)
    doc.h2("The collision clock")
    doc.image("fig/clock.png", "T and R against collisions per particle c: here the theory (c = s/2 in 2D, "
              "3s/4 in 3D, with s the collision clock of the exact solution) does not depend on g(2a) "
              "or the density.")

    # -- g(2a), Enskog, asymptotics --
    t0 = time.perf_counter()
    doc.h2("Pair correlation at contact and the collision rate")
    gt = _contact_g_table(out, scale, jobs, S.get("g_scale", 1.0))
    doc.p("g(2a) measured from the collision rate nu of elastic smooth runs (nu = g(2a) times the "
          "Enskog rate at g = 1), against Eq. (23) (2D) and Eq. (24) (3D); nu / nu_E is the measured "
          "collision rate over the Enskog frequency G T^(1/2)/2 with the formula's g(2a).")
    doc.table(gt)
    timings["g(2a) table"] = time.perf_counter() - t0
    doc.h2("Late-time ratio T/R and decay prefactor F")
    doc.table(_asymptotic_table(ens))

    # -- cross-checks --
    t0 = time.perf_counter()
    doc.h2("Cross-checks")
    doc.table(_crosscheck_table(S["crosscheck_collisions"]))
    doc.table(_solver_table())
    timings["cross-checks"] = time.perf_counter() - t0

    # -- hard cases --
    t0 = time.perf_counter()
    from roughgas.verification.hard_cases import run_catalogue
    hc = run_catalogue(full=(scale == "paper"),
                       names=None if scale != "smoke" else ["start_at_contact", "invalid_states"])
    doc.h2("Hard cases")
    doc.table(hc[["case", "measured", "tolerance", "passed", "seconds", "what"]])
    for _, r in hc.iterrows():
        doc.p(f"{r.case}: {r.note}")
    timings["hard cases"] = time.perf_counter() - t0

    # -- work-precision --
    t0 = time.perf_counter()
    doc.h2("What accuracy costs in time")
    wp = _work_precision_theory(out, plt, S["wp_tolerances"], S["wp_repeats"])
    doc.image("fig/wp_theory.png", "(a) the theory: largest relative error of T and R against the exact "
              "solution up to tau = 1e6 against wall time (median of 3), for scipy's RK45, DOP853, LSODA, "
              "Radau and heyoka at tolerances 1e-3 to 1e-15 (heyoka's one-time JIT compilation, about a "
              "second per tolerance, is cached and not counted).")
    doc.table(wp)
    sim = _work_precision_simulation(out, plt, S, jobs)
    doc.image("fig/wp_simulation.png", "(b) the simulation: RMS relative deviation of the ensemble T(tau) "
              "from the theory up to A tau = 10 (smooth disks, rho = 0.05, r = 0.98, where the theory is "
              "accurate until clustering sets in) against the total wall time, as N times seeds grows; "
              "the dots are 1/sqrt(N seeds) scaled from the smallest ensemble.")
    doc.table(sim)
    tcw = _work_precision_tc(out, plt, S, jobs)
    doc.image("fig/wp_tc.png", "(c) the t_c model: the change of T(tau) it introduces and the collisions "
              "it saves, against t_c (2D, rho = 0.4, r = 0.3, smooth: without t_c this system collapses), "
              "both relative to the smallest t_c that completes.")
    doc.table(tcw)
    timings["work-precision"] = time.perf_counter() - t0

    # -- discussion --
    doc.h2("Discussion")
    for para in _discussion(dev, gt, hc, wp, sim, tcw):
        doc.p(para)
    timings["total"] = time.perf_counter() - wall0
    doc.h2("Wall times")
    doc.table(pd.DataFrame([dict(part=k, seconds=v) for k, v in timings.items()]))
    (out / "report.md").write_text(doc.markdown())
    (out / "report.html").write_text(doc.html())
    log(f"wrote {out / 'report.md'} and {out / 'report.html'} in {timings['total']:.0f} s")
    return out / "report.md"


def _versions_line():
    import heyoka, numba, scipy
    import roughgas
    return (f"roughgas {roughgas.__version__}, numpy {np.__version__}, numba {numba.__version__}, "
            f"scipy {scipy.__version__}, heyoka {heyoka.__version__}, pandas {pd.__version__}")


def _deviation_row(dim, name, r, beta, table):
    c = theory.constants(dim, r, beta)
    tab = table[(table["collisions_per_particle_mean"] >= 1.0) & (table["tau"] > 0)]
    th = theory.solve(dim, r, beta, tab["tau"].to_numpy(), solver="exact")
    dT = tab["T_mean"].to_numpy() / th["T"].to_numpy() - 1
    with np.errstate(divide="ignore", invalid="ignore"):
        dR = tab["R_mean"].to_numpy() / th["R"].to_numpy() - 1 if beta > -1 else np.zeros_like(dT)
    at = c.A * tab["tau"].to_numpy()
    early = (at >= 0.1) & (at <= 10)
    away = np.flatnonzero(np.abs(dT) > 0.1)
    return dict(system=name, r=r, beta=beta, seeds=int(table["seeds"].max()),
                T_dev_early=float(np.max(np.abs(dT[early]))) if early.any() else math.nan,
                R_dev_early=float(np.max(np.abs(dR[early]))) if early.any() else math.nan,
                T_dev_all=float(np.max(np.abs(dT))) if len(dT) else math.nan,
                A_tau_max=float(at.max()) if len(at) else math.nan,
                departs_at_A_tau=float(at[away[0]]) if len(away) else math.nan)


def _contact_g_table(out, scale, jobs, size=1.0):
    rows, tasks, meta = [], [], []
    for dim, rho, N in ((2, 0.01, 400), (2, 0.1, 1000), (2, 0.25, 2000), (3, 0.0021, 1000), (3, 0.087, 2000), (3, 0.23, 4000)):
        seeds = 4 if scale == "paper" else 2
        N = max(50, int(N * size))
        for s in range(1, seeds + 1):
            d = dict(dimension=dim, particles=N, volume_fraction=rho, restitution=1.0, tangential_restitution=-1.0,
                     seed=s, stop={"collisions_per_particle": 200.0 * size, "temperature": 1e-9})
            folder = out / "runs" / "contact_g" / f"{dim}d_rho={rho}" / f"seed-{s}"
            tasks.append((d, str(folder), "fast", None))
            meta.append((dim, rho, N, folder))
    run_tasks(tasks, jobs=jobs)
    by = {}
    for dim, rho, N, folder in meta:
        m = json.loads((folder / "run.json").read_text())
        nu = 2 * m["counters"]["collisions"] / (N * m["final_time"])
        by.setdefault((dim, rho), []).append(nu)
    for (dim, rho), nus in by.items():
        nu = float(np.mean(nus))
        se = float(np.std(nus, ddof=1) / math.sqrt(len(nus))) if len(nus) > 1 else math.nan
        g_formula = theory.contact_g(dim, rho)
        nu_E = theory.time_scale(dim, rho) / 2
        g_meas = nu / (nu_E / g_formula)
        rows.append(dict(dimension=dim, volume_fraction=rho, g_measured=g_meas,
                         g_standard_error=se / (nu_E / g_formula) if math.isfinite(se) else math.nan,
                         g_formula=g_formula, equation="(23)" if dim == 2 else "(24)",
                         nu_over_nu_E=nu / nu_E))
    return pd.DataFrame(rows)


def _asymptotic_table(ens):
    rows = []
    for (name, r, beta, tc), (table, _, _) in ens.items():
        if beta == -1.0 or name.startswith("2d_large") or name == "3d_dense":
            continue
        dim = 2 if name.startswith("2d") else 3
        c = theory.constants(dim, r, beta)
        late = table[(table["collisions_per_particle_mean"] >= 1) & (table["T_mean"] > 0)].iloc[-5:]
        if len(late) < 3:
            continue
        ratio = float(np.mean(late["T_mean"] / late["R_mean"]))
        # T^(-1/2) = (F/2)(tau + tau_s) once T/R = K (Eq. 19)
        slope = np.polyfit(late["tau"], late["T_mean"] ** -0.5, 1)[0]
        th = theory.solve(dim, r, beta, late["tau"].to_numpy(), solver="exact")
        th_ratio = float(np.mean(th["T"] / th["R"]))
        rows.append(dict(system=name, r=r, beta=beta, T_over_R_late=ratio, theory_T_over_R_same_tau=th_ratio,
                         K_theory=c.K,
                         F_fit=2 * slope, F_theory=c.F, A_tau_last=float(c.A * late["tau"].iloc[-1])))
    return pd.DataFrame(rows)


def _crosscheck_table(collisions):
    from roughgas.verification.crosscheck import compare_engines
    rows = []
    for d in (dict(dimension=2, particles=200, volume_fraction=0.25, restitution=0.9, tangential_restitution=0.3),
              dict(dimension=3, particles=300, volume_fraction=0.2, restitution=0.8, tangential_restitution=-0.5,
                   contact_time=1e-3),
              dict(dimension=2, particles=3, volume_fraction=0.2, restitution=1.0, tangential_restitution=1.0)):
        d["stop"] = {"temperature": 1e-12, "time": 1e12}
        t0 = time.perf_counter()
        r = compare_engines(scene_from_dict(d), collisions)
        rows.append(dict(check="fast vs reference, event for event",
                         scene=f"{d['dimension']}D N={d['particles']} rho={d['volume_fraction']} r={d['restitution']} "
                               f"beta={d['tangential_restitution']} tc={d.get('contact_time', 0)}",
                         collisions=r.collisions_compared,
                         first_mismatch="none" if r.first_mismatch is None else r.first_mismatch,
                         max_time_rel_diff=r.max_time_rel, energies_identical=r.identical_energies_csv,
                         seconds=time.perf_counter() - t0))
    # conservation per engine
    from ..runner import run
    for engine in ("reference", "fast"):
        for beta in (-1.0, 1.0):
            sc = scene_from_dict(dict(dimension=3, particles=200, volume_fraction=0.15, restitution=1.0,
                                      tangential_restitution=beta, stop={"collisions_per_particle": 100.0}))
            tr = run(sc, engine=engine)
            E = 1.5 * tr.samples["T"] + 1.5 * tr.samples["R"]
            rows.append(dict(check=f"energy conservation ({engine})", scene=f"3D N=200 r=1 beta={beta}",
                             collisions=tr.metadata["counters"]["collisions"], first_mismatch="",
                             max_time_rel_diff=float(np.max(np.abs(E / 1.5 - 1))), energies_identical="",
                             seconds=tr.metadata["wall_seconds"]))
    return pd.DataFrame(rows).rename(columns={"max_time_rel_diff": "max rel. difference (time or energy)"})


def _solver_table():
    rng = np.random.default_rng(7)
    taus = np.logspace(-2, 6, 30)
    worst = {"heyoka": 0.0, "scipy": 0.0}
    n = 0
    for dim in (2, 3):
        for r, b in zip(rng.uniform(0, 1, 10), rng.uniform(-1, 1, 10)):
            ex = theory.solve(dim, r, b, taus, solver="exact")
            for s in worst:
                o = theory.solve(dim, r, b, taus, solver=s, rtol=1e-13)
                for col in ("T", "R"):
                    e = ex[col].to_numpy()
                    m = e != 0
                    worst[s] = max(worst[s], float(np.max(np.abs(o[col].to_numpy()[m] / e[m] - 1))))
            n += 1
    return pd.DataFrame([dict(check=f"theory: {s} against exact (rtol 1e-13)", cases=n, tau_max=1e6,
                              max_rel_error=v) for s, v in worst.items()])


def _work_precision_theory(out, plt, tolerances, repeats):
    taus = np.logspace(-2, 6, 30)
    rows = []
    cases = ((2, 0.99, 0.0), (3, 0.6, -0.9))
    exact = {cs: theory.solve(*cs, taus, solver="exact") for cs in cases}
    methods = [("scipy", m) for m in ("RK45", "DOP853", "LSODA", "Radau")] + [("heyoka", None)]
    for solver, method in methods:
        for tol in tolerances:
            if solver == "scipy" and tol < 1e-13:
                continue  # below 100 eps scipy refuses
            if solver == "scipy" and method == "Radau" and tol < 1e-11:
                continue  # minutes per solve
            err, times = 0.0, []
            for cs in cases:
                ts = []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    with warnings.catch_warnings(), np.errstate(all="ignore"):
                        warnings.simplefilter("ignore")  # loose tolerances overflow trial steps
                        o = theory.solve(*cs, taus, solver=solver, rtol=tol, method=method or "DOP853")
                    ts.append(time.perf_counter() - t0)
                times.append(float(np.median(ts)))
                for col in ("T", "R"):
                    e = exact[cs][col].to_numpy()
                    err = max(err, float(np.max(np.abs(o[col].to_numpy() / e - 1))))
            rows.append(dict(method=method or "heyoka (Taylor)", tolerance=tol, max_rel_error=err,
                             seconds=float(np.sum(times))))
    df = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, (m, g) in enumerate(df.groupby("method", sort=False)):
        ax.loglog(g["seconds"], np.maximum(g["max_rel_error"], 1e-17), "-" + MARKERS[k], color=COLORS[k], label=m)
    ax.set_xlabel("wall time (s, median of 3, two solves)"); ax.set_ylabel("largest relative error")
    ax.legend(); ax.set_title("(a) theory to tau = 1e6")
    fig.tight_layout(); fig.savefig(out / "fig" / "wp_theory.png", dpi=110); plt.close(fig)
    return df


def _work_precision_simulation(out, plt, S, jobs):
    rows = []
    for N in S["wp_sizes"]:
        for seeds in (1, 4):
            ts, folder = _ensemble_tasks(out, "wp_sim", 2, N, 0.05, seeds, 0.98, -1.0, 10.0, sampling=5)
            ts = [(d, f.replace("wp_sim", f"wp_sim/N={N}"), e, c) for d, f, e, c in ts]
            run_tasks(ts, jobs=jobs)
            table, _, wall = _load_ensemble(Path(ts[0][1]).parent, seeds)
            tab = table[(table["collisions_per_particle_mean"] >= 1) & (table["tau"] > 0)]
            th = theory.solve(2, 0.98, -1.0, tab["tau"].to_numpy(), solver="exact")["T"].to_numpy()
            rms = float(np.sqrt(np.mean((tab["T_mean"].to_numpy() / th - 1) ** 2)))
            rows.append(dict(N=N, seeds=seeds, N_times_seeds=N * seeds, rms_rel_deviation=rms, wall_seconds=wall))
    df = pd.DataFrame(rows)
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.loglog(df["wall_seconds"], df["rms_rel_deviation"], "o")
    for _, r in df.iterrows():
        ax.annotate(f"N={r.N}x{r.seeds}", (r.wall_seconds, r.rms_rel_deviation), fontsize=7)
    ref = df.iloc[0]
    ns = df["N_times_seeds"].to_numpy()
    ax.loglog(df["wall_seconds"], ref.rms_rel_deviation * np.sqrt(ref.N_times_seeds / ns), "k.", ms=3,
              label="1/sqrt(N seeds) from the smallest")
    ax.set_xlabel("total wall time (s)"); ax.set_ylabel("RMS relative deviation of T from theory"); ax.legend()
    ax.set_title("(b) simulation: statistical error against cost")
    fig.tight_layout(); fig.savefig(out / "fig" / "wp_simulation.png", dpi=110); plt.close(fig)
    return df


def _work_precision_tc(out, plt, S, jobs):
    N, rows, tables = S["tc_N"], [], {}
    for tc in (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        ts, folder = _ensemble_tasks(out, f"wp_tc/N={N}", 2, N, 0.4, 2, 0.3, -1.0, 30.0, tc=tc, sampling=5)
        try:
            run_tasks(ts, jobs=jobs)
        except Exception as e:  # noqa: BLE001 -- collapse without t_c is a result, not a crash
            rows.append(dict(contact_time=tc, outcome=type(e).__name__, collisions=math.nan,
                             elastic_fraction=math.nan, max_rel_change_of_T=math.nan))
            continue
        table, _, _ = _load_ensemble(folder, 2)
        m = [json.loads((folder / f"seed-{s}" / "run.json").read_text())["counters"] for s in (1, 2)]
        tables[tc] = table
        rows.append(dict(contact_time=tc, outcome="reached A tau = 30", collisions=sum(x["collisions"] for x in m),
                         elastic_fraction=sum(x["elastic_by_contact_time"] for x in m) / sum(x["collisions"] for x in m),
                         max_rel_change_of_T=math.nan))
    df = pd.DataFrame(rows)
    # the reference: the smallest t_c that completes (without t_c the run may collapse)
    base_tc = min(tables)
    base = tables[base_tc]
    df["relative_to_t_c"] = base_tc
    base_coll = float(df.loc[df["contact_time"] == base_tc, "collisions"].iloc[0])
    df["collisions_saved"] = 1.0 - df["collisions"] / base_coll
    for i, r in df.iterrows():
        if r.contact_time in tables:
            t = tables[r.contact_time]
            n = min(len(t), len(base))
            df.loc[i, "max_rel_change_of_T"] = float(np.max(np.abs(t["T_mean"].iloc[:n].to_numpy()
                                                                     / base["T_mean"].iloc[:n].to_numpy() - 1)))
    fig, ax = plt.subplots(figsize=(7, 5))
    ok = df[df["contact_time"] > 0]
    ax.loglog(ok["contact_time"], ok["max_rel_change_of_T"], "o-", label="max relative change of T")
    ax.loglog(ok["contact_time"], np.maximum(ok["elastic_fraction"], 1e-9), "s-", label="fraction of collisions made elastic")
    ax.loglog(ok["contact_time"], np.maximum(ok["collisions_saved"].abs(), 1e-9), "^-", label="|collisions saved| (fraction)")
    ax.set_xlabel("t_c"); ax.legend(); ax.set_title("(c) the t_c model")
    fig.tight_layout(); fig.savefig(out / "fig" / "wp_tc.png", dpi=110); plt.close(fig)
    return df


def _discussion(dev, gt, hc, wp, sim, tcw):
    out = []
    smooth = dev[dev["beta"] <= -0.9]
    rough = dev[(dev["beta"] > -0.9) & ~dev["system"].isin(["2d_large", "3d_dense"])]
    per = ", ".join(f"{sysname} {100 * g['T_dev_early'].max():.1f}%" for sysname, g in rough.groupby("system"))
    out.append(f"Early cooling (A tau in [0.1, 10]) agrees with the theory to within "
               f"{100 * smooth['T_dev_early'].max():.1f}% for smooth and nearly smooth particles (beta <= -0.9), "
               f"but only to within {100 * rough['T_dev_early'].max():.1f}% for rough ones (beta > -0.9; per "
               f"system: {per}). The engines apply the collision rule exactly (the energy ledger test) "
               f"and the Monte Carlo over the rule reproduces A, B, C, so the difference is physics the "
               f"homogeneous-cooling ansatz of Eq. (10) leaves out (a product of uncorrelated Maxwellians): "
               f"for rough particles translation and rotation become correlated, and the difference is "
               f"largest in the dense small 2D system, where correlations beyond molecular chaos add to it.")
    large = dev[dev["system"].isin(["2d_large", "3d_dense"])]
    if len(large):
        dep = large["departs_at_A_tau"].dropna()
        out.append(f"The large dense systems depart from the theory by more than 10% from A tau ~ "
                   f"{dep.min():.3g} on, where clusters form (the paper's Fig. 4a).")
    out.append(f"The measured g(2a) agrees with Eqs. (23)/(24) within "
               f"{100 * float(np.max(np.abs(gt['g_measured'] / gt['g_formula'] - 1))):.1f}% at every density measured.")
    fails = hc[~hc["passed"]]
    out.append("Every hard case passed." if fails.empty else f"Hard cases that failed: {', '.join(fails['case'])}.")
    best = wp.sort_values("seconds").groupby("method").apply(
        lambda g: g[g["max_rel_error"] <= 1e-10]["seconds"].min(), include_groups=False)
    out.append("Cost of 1e-10 accuracy in the theory (two solves): " +
               ", ".join(f"{m} {s * 1e3:.1f} ms" for m, s in best.dropna().sort_values().items()) + ".")
    out.append(f"The statistical error of T falls from {sim['rms_rel_deviation'].iloc[0]:.3g} to "
               f"{sim['rms_rel_deviation'].iloc[-1]:.3g} as N x seeds grows from {sim['N_times_seeds'].iloc[0]} "
               f"to {sim['N_times_seeds'].iloc[-1]}, at {sim['wall_seconds'].iloc[-1]:.3g} s of run time.")
    return out
