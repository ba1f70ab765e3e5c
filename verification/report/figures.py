"""Figures: tables and theory curves in, one PNG out.

One abstraction: each function draws one figure from data it is given (ensemble tables, theory
curves, result tables), writes it and returns its manifest entry (file, the y label of every
panel); it computes no number that the text quotes and words no caption.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.transforms as mtransforms  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["COLORS", "MARKERS", "QUANTITIES", "fig1", "cooling", "fig8", "fig9", "clock",
           "wp_theory", "wp_simulation", "wp_tc", "scaled", "point_label", "gaussian_tr", "gaussian_cumulants",
           "gaussian_distributions", "wp_ratio"]

COLORS = ["#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02", "#a6761d"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]
SOLVER_STYLES = (("exact", "-", 1.6), ("heyoka", "--", 1.0), ("scipy", ":", 1.0))


def _save(fig, path: Path) -> dict:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    entry = dict(file=Path(path).name, ylabels=[ax.get_ylabel() for ax in fig.axes if ax.get_visible()],
                 nonpositive_on_log=_nonpositive_on_log(fig))
    plt.close(fig)
    return entry


def _nonpositive_on_log(fig) -> int:
    """How many points drawn in data coordinates on a log y axis are <= 0 (matplotlib would hide
    or floor them): 0 in every figure of the report."""
    n = 0
    for ax in fig.axes:
        if ax.get_yscale() != "log":
            continue
        for line in ax.get_lines():
            if line.get_transform() is ax.transData:
                y = np.asarray(line.get_ydata(), float)
                n += int(np.sum(y[np.isfinite(y)] <= 0))
    return n


def point_label(N, seeds) -> str:
    """'N=50, 1 seed' (the table's numbers may arrive as floats)."""
    n = int(seeds)
    return f"N={int(N)}, {n} seed{'' if n == 1 else 's'}"


def _g(dim):
    return 2.0 if dim == 2 else 1.0


#: the scaled axes of Figs. 2-7: name -> (function of (constants, T, R, dim), label per dim)
QUANTITIES = {
    "T": (lambda c, T, R, dim: T, {2: "T", 3: "T"}),
    "R": (lambda c, T, R, dim: R * c.A / (_g(dim) * c.B), {2: "R A/(2B)", 3: "R A/B"}),
    "ratio": (lambda c, T, R, dim: (_g(dim) * c.B / c.A) * T / R, {2: "(2B/A) T/R", 3: "(B/A) T/R"}),
}


def scaled(qname, c, T, R, dim):
    with np.errstate(divide="ignore", invalid="ignore"):
        return QUANTITIES[qname][0](c, np.asarray(T), np.asarray(R), dim)


def _theory(ax, a_grid, c, curves, qname, dim, color, label):
    for solver, ls, lw in SOLVER_STYLES:
        T, R = curves[solver]
        ax.plot(a_grid, scaled(qname, c, T, R, dim), ls, color=color, lw=lw,
                label=(f"theory ({solver})" if label else None))


def fig1(path, b, curves, maxima) -> dict:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, dim in zip(axes, (2, 3)):
        ax.plot(b, curves[dim]["F"], label="F")
        ax.plot(b, curves[dim]["F_sqrtK"], label="F sqrt(K)")
        for row in maxima[maxima["dimension"] == dim].itertuples():
            which = "tr" if row.quantity == "F" else "rot"
            ax.plot([row.beta_max], [row.value], "k*", ms=10)
            ax.annotate(f"beta_{which}^max = {row.beta_max:.3f}", (row.beta_max, row.value),
                        textcoords="offset points", xytext=(5, 5))
        ax.set_xlabel("beta"); ax.set_ylabel("F, F sqrt(K)"); ax.set_title(f"{dim}D, r = 0.99"); ax.legend()
    return _save(fig, path)


def cooling(path, fig_no, dim, qname, theory_by_beta, series, ylim=None) -> dict:
    """theory_by_beta: [(beta, constants, a_grid, curves)]; series: [(system, beta, A tau, T, R,
    T_sem, R_sem, constants)].  The T/R ratio is drawn on a linear axis so that gaps at the plateau show."""
    label = QUANTITIES[qname][1][dim]
    fig, ax = plt.subplots(figsize=(8, 5.5))
    betas = [b for b, *_ in theory_by_beta]
    systems = list(dict.fromkeys(s[0] for s in series))
    for bi, (beta, c, a_grid, curves) in enumerate(theory_by_beta):
        _theory(ax, a_grid, c, curves, qname, dim, COLORS[bi % len(COLORS)], label=(bi == 0))
    for system, beta, x, T, R, Tse, Rse, c in series:
        col = COLORS[betas.index(beta) % len(COLORS)]
        y = scaled(qname, c, T, R, dim)
        yerr = Tse if qname == "T" else (Rse * c.A / (_g(dim) * c.B) if qname == "R" else None)
        ax.errorbar(x, y, yerr=yerr, fmt=MARKERS[systems.index(system) % len(MARKERS)], ms=4, color=col,
                    mfc="none", lw=0.8, label=f"{system} (beta = {beta:g})")
    ax.set_xscale("log")
    if qname == "ratio":
        ax.set_ylim(*ylim)
    else:
        ax.set_yscale("log")
    ax.set_xlabel("A tau"); ax.set_ylabel(label)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"Fig. {fig_no}: {label} against A tau, {dim}D, r = 0.99"
                 + (" (linear axis)" if qname == "ratio" else ""))
    return _save(fig, path)


def fig8(path, c, a_grid, curves, table, power_law) -> dict:
    """power_law: (A tau grid, R A/B of Eq. (25), alpha)."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for qi, (q, lab) in enumerate((("T", "T"), ("R", "R A/B"), ("ratio", "(B/A) T/R"))):
        col = COLORS[qi]
        _theory(ax, a_grid, c, curves, q, 3, col, label=(qi == 0))
        ax.plot(c.A * table["tau"], scaled(q, c, table["T_mean"], table["R_mean"], 3),
                MARKERS[qi], mfc="none", color=col, ms=4, label=f"{lab}, 3d_medium")
    xs, ys, alpha = power_law
    ax.plot(xs, ys, "k-", lw=0.8, label=f"Eq. (25): tau^-alpha, alpha = {alpha:.3f}")
    ax.set_xscale("log"); ax.set_yscale("log"); ax.set_xlabel("A tau")
    ax.set_ylabel("T, R A/B, (B/A) T/R"); ax.legend(fontsize=7)
    ax.set_title("Fig. 8: 3D medium, r = 0.6, beta = -0.9")
    return _save(fig, path)


def fig9(path, rows) -> dict:
    """rows: [(r, constants, a_grid, curves, table)]."""
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for ri, (r, c, a_grid, curves, table) in enumerate(rows):
        col = COLORS[ri % len(COLORS)]
        _theory(ax, a_grid, c, curves, "T", 3, col, label=(ri == 0))
        ax.plot(c.A * table["tau"], table["T_mean"], MARKERS[ri % len(MARKERS)], mfc="none", color=col, ms=4,
                label=f"r = {r}")
    ax.set_xscale("log"); ax.set_yscale("log"); ax.set_xlabel("A tau"); ax.set_ylabel("T"); ax.legend(fontsize=7)
    ax.set_title("Fig. 9: 3D medium, beta = -0.9, several r")
    return _save(fig, path)


def clock(path, panels) -> dict:
    """panels: [(system, [(beta, coll, T_th, R_th, table)])]."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (name, lines) in zip(axes, panels):
        for bi, (beta, coll, T, R, table) in enumerate(lines):
            col = COLORS[bi % len(COLORS)]
            c_s, T_s, R_s = (table[k].to_numpy() for k in ("collisions_per_particle_mean", "T_mean", "R_mean"))
            ax.plot(coll, T, "-", color=col)
            ax.plot(c_s, T_s, "o", ms=3, mfc="none", color=col, label=f"beta = {beta:g}")
            if beta > -1:   # R = 0 at the start cannot be drawn on the log axis
                ax.plot(coll[R > 0], R[R > 0], "--", color=col)
                ax.plot(c_s[R_s > 0], R_s[R_s > 0], "s", ms=3, mfc="none", color=col)
        ax.set_yscale("log"); ax.set_xlabel("collisions per particle"); ax.set_ylabel("T, R")
        ax.set_title(f"{name}: T (o, -) and R (s, --)")
        ax.legend(fontsize=7)
    return _save(fig, path)


def wp_theory(path, df, repeats) -> dict:
    fig, ax = plt.subplots(figsize=(7, 5))
    zero = df["max_rel_error"] <= 0
    for k, (m, g) in enumerate(df[~zero].groupby("method", sort=False)):
        ax.loglog(g["seconds"], g["max_rel_error"], "-" + MARKERS[k % len(MARKERS)], color=COLORS[k % len(COLORS)],
                  label=m)
    _zeros_at_axis(ax, df.loc[zero, "seconds"], "k", "error exactly 0 (drawn at the axis)")
    ax.set_xlabel(f"wall time (s, median of {repeats}, two solves)"); ax.set_ylabel("largest relative error")
    ax.legend(); ax.set_title("(a) theory to tau = 1e6")
    return _save(fig, path)


def wp_simulation(path, df) -> dict:
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.loglog(df["wall_seconds"], df["rms_rel_deviation"], "o", label="ensemble")
    for r in df.itertuples():
        ax.annotate(point_label(r.N, r.seeds), (r.wall_seconds, r.rms_rel_deviation), fontsize=7)
    ref = df.iloc[0]
    ns = df["N_times_seeds"].to_numpy()
    ax.loglog(df["wall_seconds"], ref.rms_rel_deviation * np.sqrt(ref.N_times_seeds / ns), "k.", ms=3,
              label="1/sqrt(N seeds) from the smallest")
    ax.set_xlabel("total wall time (s)"); ax.set_ylabel("RMS relative deviation of T from theory"); ax.legend()
    ax.set_title("(b) simulation: statistical error against cost")
    return _save(fig, path)


def _zeros_at_axis(ax, xs, color, label, marker="v", row=0):
    """Exact zeros cannot sit on a log axis: mark them just above its bottom edge (in axes
    coordinates, one row per series), with a legend entry."""
    xs = np.asarray(xs, float)
    if len(xs):
        tr = mtransforms.blended_transform_factory(ax.transData, ax.transAxes)
        ax.plot(xs, np.full(len(xs), 0.03 + 0.04 * row), marker, color=color, ms=8, transform=tr, clip_on=False,
                linestyle="none", label=label)


def wp_tc(path, df) -> dict:
    fig, ax = plt.subplots(figsize=(7, 5))
    ok = df[(df["contact_time"] > 0) & np.isfinite(df["collisions"])]
    series = (("max_rel_change_of_T", "o", "max relative change of T"),
              ("elastic_fraction", "s", "fraction of collisions made elastic"),
              ("collisions_saved", "^", "|collisions saved| (fraction)"))
    for k, (col, mk, lab) in enumerate(series):
        v = ok[col].abs()
        pos = v > 0
        ax.loglog(ok.loc[pos, "contact_time"], v[pos], mk + "-", color=COLORS[k], label=lab)
        _zeros_at_axis(ax, ok.loc[v == 0, "contact_time"], COLORS[k], f"{lab} = 0 (exact; at the axis)", mk, row=k)
    ax.set_xlabel("t_c"); ax.set_ylabel("relative change / fraction"); ax.legend(fontsize=7)
    ax.set_title("(c) the t_c model")
    return _save(fig, path)


# ---- what the Gaussian theory leaves out -----------------------------------------------------------
def _beta_colors(betas):
    return {b: COLORS[i % len(COLORS)] for i, b in enumerate(sorted(betas))}


def gaussian_tr(path, curves, gaps, system) -> dict:
    """Rows: T/T_theory and R/R_theory against A tau (ED symbols with standard-error bars, DSMC
    lines with a band of one standard error), one column per r; last row: the late-time T/R over
    K and F over F (Eq. 18) against beta, ED and DSMC."""
    cv = curves[curves["system"] == system]
    rs = sorted(cv["r"].unique())
    col = _beta_colors(cv["beta"].unique())
    fig, axes = plt.subplots(3, len(rs), figsize=(5.5 * len(rs), 11), squeeze=False)
    for j, r in enumerate(rs):
        for i, q in enumerate(("T", "R")):
            ax = axes[i, j]
            for beta in sorted(cv["beta"].unique()):
                for eng in ("DSMC", "ED"):
                    d = cv[(cv["r"] == r) & (cv["beta"] == beta) & (cv["engine"] == eng) & (cv["quantity"] == q)
                           & (cv["A_tau"] > 0) & (cv["theory"] > 0)]
                    y, e = d["mean"] / d["theory"], d["sem"] / d["theory"]
                    if eng == "DSMC":
                        ax.plot(d["A_tau"], y, "-", color=col[beta], lw=1.2, label=f"DSMC, beta = {beta:g}")
                        ax.fill_between(d["A_tau"], y - e, y + e, color=col[beta], alpha=0.25, lw=0)
                    else:
                        ax.errorbar(d["A_tau"], y, yerr=e, fmt="o", ms=3, color=col[beta], mfc="none",
                                    label=f"ED, beta = {beta:g}")
            ax.axhline(1.0, color="k", lw=0.8, label="theory, Eqs. (15)/(21)")
            ax.set_xscale("log"); ax.set_xlabel("A tau"); ax.set_ylabel(f"{q} / {q}_theory")
            ax.set_title(f"{system}, r = {r:g}")
            if i == 0 and j == 0:
                ax.legend(fontsize=6, ncol=2)
    g = gaps[gaps["system"] == system]
    for j, (q, lab) in enumerate((("T/R late", "late T/R / K"), ("F late", "late F / F (Eq. 18)"))):
        ax = axes[2, min(j, len(rs) - 1)] if len(rs) > 1 else axes[2, 0]
        for k, r in enumerate(rs):
            d = g[(g["quantity"] == q) & (g["r"] == r)]
            for eng, mk, dx in (("DSMC", "s", -0.04), ("ED", "o", 0.04)):
                ax.errorbar(d["beta"] + dx + 0.015 * k, d[eng] / d["theory"], yerr=d[f"{eng}_se"] / d["theory"],
                            fmt=mk, color=COLORS[k], mfc="none" if eng == "ED" else COLORS[k],
                            label=f"{eng}, r = {r:g}")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xlabel("beta"); ax.set_ylabel(lab); ax.legend(fontsize=7)
    return _save(fig, path)


def gaussian_cumulants(path, curves, system) -> dict:
    """The cumulants against A tau, one row per r, one column per cumulant: ED symbols with
    standard-error bars, DSMC lines with a one-standard-error band, the Gaussian value dashed."""
    cv = curves[curves["system"] == system]
    rs = sorted(cv["r"].unique())
    qs = [q for q in ("a20", "a02", "a11", "vw_alignment") if q in set(cv["quantity"])]
    col = _beta_colors(cv["beta"].unique())
    fig, axes = plt.subplots(len(rs), len(qs), figsize=(4.2 * len(qs), 3.6 * len(rs)), squeeze=False)
    for i, r in enumerate(rs):
        for j, q in enumerate(qs):
            ax = axes[i, j]
            for beta in sorted(cv["beta"].unique()):
                for eng in ("DSMC", "ED"):
                    d = cv[(cv["r"] == r) & (cv["beta"] == beta) & (cv["engine"] == eng) & (cv["quantity"] == q)
                           & (cv["A_tau"] > 0)]
                    d = d[np.isfinite(d["mean"])]
                    if eng == "DSMC":
                        ax.plot(d["A_tau"], d["mean"], "-", color=col[beta], lw=1.2, label=f"DSMC, beta = {beta:g}")
                        ax.fill_between(d["A_tau"], d["mean"] - d["sem"], d["mean"] + d["sem"], color=col[beta],
                                        alpha=0.25, lw=0)
                    else:
                        ax.errorbar(d["A_tau"], d["mean"], yerr=d["sem"], fmt="o", ms=2.5, color=col[beta],
                                    mfc="none", label=f"ED, beta = {beta:g}")
            ax.axhline(1 / 3 if q == "vw_alignment" else 0.0, color="k", ls="--", lw=0.8, label="Gaussian")
            ax.set_xscale("log"); ax.set_xlabel("A tau"); ax.set_ylabel(q); ax.set_title(f"{system}, r = {r:g}")
            if i == 0 and j == 0:
                ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def gaussian_distributions(path, dist, system) -> dict:
    """Speed and spin densities in thermal units at the last sample (seed 1), log y: ED symbols,
    DSMC lines, the Maxwellian black; one row per r.  Empty bins are not drawn."""
    dd = dist[dist["system"] == system]
    rs = sorted(dd["r"].unique())
    col = _beta_colors(dd["beta"].unique())
    fig, axes = plt.subplots(len(rs), 2, figsize=(11, 3.8 * len(rs)), squeeze=False)
    for i, r in enumerate(rs):
        for j, (q, lab) in enumerate((("v", "speed density"), ("omega", "spin density"))):
            ax = axes[i, j]
            first = True
            drawn = dd[(dd["r"] == r) & (dd["quantity"] == q) & (dd["density"] > 0)]
            xmax = float(drawn["x"].max()) if len(drawn) else 0.0
            floor = 0.3 * float(drawn["density"].min()) if len(drawn) else 0.0
            for beta in sorted(dd["beta"].unique()):
                for eng in ("DSMC", "ED"):
                    d = dd[(dd["r"] == r) & (dd["beta"] == beta) & (dd["engine"] == eng) & (dd["quantity"] == q)]
                    d = d[d["density"] > 0]
                    if eng == "DSMC":
                        ax.plot(d["x"], d["density"], "-", color=col[beta], lw=1.0, label=f"DSMC, beta = {beta:g}")
                    else:
                        ax.plot(d["x"], d["density"], "o", ms=2.5, color=col[beta], mfc="none",
                                label=f"ED, beta = {beta:g}")
                    if first and len(d):
                        m = dd[(dd["r"] == r) & (dd["quantity"] == q) & (dd["maxwellian"] > floor)
                           & (dd["x"] <= xmax)]
                        m = m.drop_duplicates("x").sort_values("x")
                        ax.plot(m["x"], m["maxwellian"], "k-", lw=1.6, label="Maxwellian")
                        first = False
            ax.set_yscale("log"); ax.set_xlabel("x (thermal units)"); ax.set_ylabel(lab)
            ax.set_title(f"{system}, r = {r:g}, {q}")
            if i == 0 and j == 0:
                ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def wp_ratio(path, df) -> dict:
    """Standard error (filled) and |deviation from K| (open) of the late-time T/R, relative to K,
    against the CPU seconds of the runs, per engine."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for k, eng in enumerate(("ED", "DSMC")):
        d = df[df["engine"] == eng]
        ax.loglog(d["cpu_seconds"], d["rel_standard_error"], MARKERS[k], color=COLORS[k],
                  label=f"{eng}: standard error over seeds")
        dev = d["rel_deviation_from_K"].abs()
        pos = dev > 0
        ax.loglog(d.loc[pos, "cpu_seconds"], dev[pos], MARKERS[k], color=COLORS[k], mfc="none",
                  label=f"{eng}: |T/R / K - 1|")
        for r in d.itertuples():
            ax.annotate(point_label(r.N, r.seeds), (r.cpu_seconds, r.rel_standard_error), fontsize=6)
    ax.set_xlabel("CPU seconds of the runs"); ax.set_ylabel("relative error of the late-time T/R")
    ax.legend(fontsize=7); ax.set_title("(d) late-time T/R: ED against DSMC")
    return _save(fig, path)
