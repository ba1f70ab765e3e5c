"""Text: every sentence and caption of the report, each computed from this report's tables.

One abstraction: a function per paragraph or caption takes the tables it speaks of and returns
the words; a number, a comparison ("above", "within", "all") or a name in the text is read from
those tables here, never typed in.  What the paper says is marked as the paper's.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .data import EARLY

__all__ = ["intro", "systems_paragraph", "fig1_caption", "cooling_intro", "cooling_caption",
           "deviation_intro", "smooth_rough_sentence", "large_systems_sentence", "se_sentence",
           "fig8_caption", "fig9_caption", "clock_caption", "g_paragraph", "mc_paragraph",
           "wp_theory_caption", "wp_simulation_caption", "wp_tc_caption", "discussion",
           "LARGE_DENSE", "Z_FLAG", "gaussian_intro", "gaussian_gap_sentences", "gaussian_cumulant_sentences",
           "gaussian_tr_caption", "gaussian_cumulant_caption", "gaussian_distribution_caption",
           "wp_ratio_caption", "wp_ratio_sentence", "GAP_QUANTITIES"]

LARGE_DENSE = ("2d_large", "3d_dense")
#: a deviation of more than this many standard errors is named in the text
Z_FLAG = 3.0
_EARLY = f"A tau in [{EARLY[0]:g}, {EARLY[1]:g}]"


def _pct(x) -> str:
    return f"{100 * x:.1f}%"


def _row_name(r) -> str:
    s = f"{r['system']} at beta = {r['beta']:g}"
    return s + (f", r = {r['r']:g}" if r["system"].endswith("fig9") else "")


def _seeds(n) -> str:
    n = int(n)
    return f"{n} seed" + ("" if n == 1 else "s")


def intro(scale, machine, versions) -> str:
    return (f"Scale '{scale}'. Every number and curve below was computed by this report from the runs "
            f"under runs/ (finished runs whose files are present are reused) and the theory. Machine: "
            f"{machine}; versions: {versions}. Units: m = 1, 2a = 1, T_tr(0) = 1 (README). Seeds are 1..n "
            f"for every ensemble; the scene of every run is in runs/*/*/seed-*/scene.toml.")


def systems_paragraph(systems: pd.DataFrame, scale) -> str:
    run = systems[systems["N"] != "not run"]
    diff = run[run["N"] != run["N_paper"]]
    left = systems[systems["N"] == "not run"]
    s = (f"The systems at scale '{scale}': N, volume fraction and seeds per system, next to N at the "
         f"paper scale (the paper's N).")
    if len(diff):
        s += " Smaller than the paper's here: " + ", ".join(
            f"{r.system} (N = {r.N} against {r.N_paper})" for r in diff.itertuples()) + "."
    if len(left):
        s += " Not run at this scale: " + ", ".join(
            f"{r.system} (N = {r.N_paper} in the paper)" for r in left.itertuples()) + "."
    return s


def fig1_caption(maxima: pd.DataFrame) -> str:
    m2 = maxima[maxima["dimension"] == 2].set_index("quantity")["beta_max"]
    return (f"Fig. 1: F and F sqrt(K) (y) against beta (x) at r = 0.99 (Eqs. 17-19, 22), 2D (left) and 3D "
            f"(right); maxima marked. Computed here in 2D: beta_tr^max = {m2['F']:.3f}, beta_rot^max = "
            f"{m2['F_sqrtK']:.3f}; the paper reads about 0.17 and -0.29.")


def cooling_intro(spread: float) -> str:
    return ("Symbols: ensemble means of the fast engine with standard-error bars (after the first "
            "collision per particle); curves: the theory, Eqs. (15)/(21), solved exactly (solid), with "
            "heyoka (dashed) and with scipy (dotted), at rtol = 1e-12. Measured on every theory curve of "
            f"Figs. 2-9: the largest relative difference of heyoka or scipy from the exact solution, in T "
            f"or R, is {spread:.1e}.")


def cooling_caption(fig_no, dim, qname, label, ensembles, betas_drawn, ylim=None) -> str:
    """ensembles: rows of the deviation table drawn in this figure."""
    by = {}
    for r in ensembles:
        by.setdefault(r["system"], (r["N"], r["seeds"], []))[2].append(r["beta"])
    systems = "; ".join(f"{s} (N = {N}, {_seeds(n)}, beta = {', '.join(f'{b:g}' for b in bs)})"
                        for s, (N, n, bs) in by.items())
    what = {"T": "the translational temperature T", "R": f"the scaled rotational temperature {label}",
            "ratio": f"the scaled ratio {label}, whose plateau is (g B/A) K"}[qname]
    s = (f"Fig. {fig_no}: {what} (y) against A tau (x), {dim}D, r = 0.99, for beta = "
         f"{', '.join(f'{b:g}' for b in betas_drawn)} (colours). Symbols: {systems or 'no ensemble at this scale'}.")
    if qname == "ratio":
        s += (f" Linear y axis, shown from {ylim[0]:g} to {ylim[1]:.3g} (twice the largest plateau), so that "
              f"gaps at the plateau show; earlier points above it lie off the axis; no error bars (the "
              f"standard error of a ratio of means is not computed).")
    if qname != "T" and dim == 2:
        s += " beta = -1 is left out: B = 0 and R stays 0."
    return s


def deviation_intro() -> str:
    return (f"For each ensemble: the largest relative deviation of T and R from the exact theory for "
            f"{_EARLY} (early, homogeneous), over the whole run, and the first A tau at which T departs "
            f"by more than 10%. The same in standard errors of the ensemble mean, dev/SE = (mean - "
            f"theory)/SE at each sample: its smallest and largest value for T in {_EARLY}, the largest "
            f"|dev|/SE of R there and of T over the whole run (samples are correlated in time; one seed "
            f"gives no standard error, nan).")


def smooth_rough_sentence(dev: pd.DataFrame) -> str:
    smooth = dev[(dev["beta"] <= -0.9) & dev["T_dev_early"].notna()]
    rough = dev[(dev["beta"] > -0.9) & ~dev["system"].isin(LARGE_DENSE) & dev["T_dev_early"].notna()]
    if smooth.empty or rough.empty:
        return ""
    ws, wr = smooth.loc[smooth["T_dev_early"].idxmax()], rough.loc[rough["T_dev_early"].idxmax()]
    per = ", ".join(f"{n} {_pct(g['T_dev_early'].max())}" for n, g in rough.groupby("system", sort=False))
    conj = "but only" if wr["T_dev_early"] > ws["T_dev_early"] else "and"
    return (f"Early cooling ({_EARLY}) agrees with the theory to within {_pct(ws['T_dev_early'])} for "
            f"smooth and nearly smooth particles (beta <= -0.9; all {len(smooth)} such ensembles, the Fig. 9 "
            f"ones included; largest: {_row_name(ws)}), {conj} to within {_pct(wr['T_dev_early'])} for "
            f"rough ones (beta > -0.9, without {' and '.join(LARGE_DENSE)}; per system: {per}; largest: "
            f"{_row_name(wr)}).")


def large_systems_sentence(dev: pd.DataFrame, measured=()) -> str:
    """``measured``: the large systems whose runs carry flow_energy and density_contrast (the
    section "The ladder")."""
    large = dev[dev["system"].isin(LARGE_DENSE)]
    if large.empty:
        return ""
    parts = []
    for r in large.to_dict("records"):
        if math.isfinite(r["departs_at_A_tau"]):
            parts.append(f"{_row_name(r)} departs from A tau = {r['departs_at_A_tau']:.3g}")
        else:
            parts.append(f"{_row_name(r)} stays within 10% up to its last sample, A tau = {r['A_tau_max']:.3g}")
    n = int(large["departs_at_A_tau"].notna().sum())
    return (f"Departure of T from the theory by more than 10% in the large dense systems: {n} of {len(large)} "
            f"ensembles depart ({'; '.join(parts)}). The paper attributes such departures to clustering "
            f"(its Fig. 4a)"
            + (f"; the section 'The ladder' measures the flow field and the density contrast of "
               f"{' and '.join(measured)}" if measured else "")
            + (f"; clusters are not measured for {' and '.join(n for n in LARGE_DENSE if n not in measured)}"
               if any(n not in measured for n in LARGE_DENSE) else "") + ".")


def se_sentence(dev: pd.DataFrame) -> str:
    z = dev[["T_dev_over_SE_early_min", "T_dev_over_SE_early_max"]].abs().max(axis=1)
    flagged = dev[z > Z_FLAG]
    no_se = int(dev["T_dev_over_SE_early_max"].isna().sum())
    seeds = sorted({int(n) for n in dev.loc[dev["T_dev_over_SE_early_max"].notna(), "seeds"]})
    if seeds and seeds[0] < 10:
        tail_se = (f" The standard errors rest on {', '.join(map(str, seeds))} seeds per ensemble; with few seeds "
                   f"an SE is itself uncertain by a large factor.")
    else:
        tail_se = ""
    tail = tail_se + (f" {no_se} of {len(dev)} ensembles have no standard error in {_EARLY} (one seed, or no sample "
            f"there)." if no_se else "")
    if flagged.empty:
        return (f"In standard errors: no ensemble's T lies more than {Z_FLAG:g} SE from the theory in "
                f"{_EARLY} (largest |dev|/SE {float(z.max()):.1f}).{tail}")
    parts = []
    for r in flagged.to_dict("records"):
        lo, hi = r["T_dev_over_SE_early_min"], r["T_dev_over_SE_early_max"]
        if lo > 0:
            parts.append(f"{_row_name(r)}: {lo:.1f} to {hi:.1f} SE above the theory")
        elif hi < 0:
            parts.append(f"{_row_name(r)}: {-hi:.1f} to {-lo:.1f} SE below the theory")
        else:
            parts.append(f"{_row_name(r)}: from {lo:.1f} to {hi:.1f} SE (both signs)")
    return (f"In standard errors, T lies more than {Z_FLAG:g} SE from the theory somewhere in {_EARLY} in "
            f"{len(flagged)} of {len(dev)} ensembles: " + "; ".join(parts) + f".{tail}")


def fig8_caption(alpha, seeds, N) -> str:
    return (f"Fig. 8: T, R A/B and (B/A) T/R (y) against A tau (x) for 3d_medium (N = {N}, {_seeds(seeds)}), "
            f"r = 0.6, beta = -0.9, t_c = 1e-6; the straight line is R ~ tau^-alpha of Eq. (25) with "
            f"alpha = 2C/A = {alpha:.3f} from the exact constants, through the theory at A tau = 10.")


def fig9_caption(rs, tcs, seeds, N) -> str:
    with_tc = [f"{r:g}" for r, tc in zip(rs, tcs) if tc > 0]
    return (f"Fig. 9: T (y) against A tau (x) for 3d_medium (N = {N}, {_seeds(seeds)}), beta = -0.9 and "
            f"r = {', '.join(f'{r:g}' for r in rs)}" + (f" (t_c = 1e-6 for r = {', '.join(with_tc)})" if with_tc else "")
            + "; curves: the theory.")


def clock_caption(panels) -> str:
    desc = "; ".join(f"{name} (N = {N}, {_seeds(n)}, beta = {', '.join(f'{b:g}' for b in betas)})"
                     for name, N, n, betas in panels)
    return ("T and R (y, log) against collisions per particle c (x): " + desc + ". Curves: the theory, "
            "with c = s/2 in 2D and 3s/4 in 3D (s the collision clock of the exact solution), which does "
            "not depend on g(2a) or the density; symbols: ensemble means. R = 0 at c = 0 lies off the log "
            "axis and is not drawn.")


def g_paragraph(gt: pd.DataFrame) -> str:
    return ("g(2a) measured from the collision rate nu of elastic smooth runs (nu = g(2a) times the "
            "Enskog rate at g = 1), against Eq. (23) (2D) and Eq. (24) (3D); nu / nu_E is the measured "
            "collision rate over the Enskog frequency G T^(1/2)/2 with the formula's g(2a); dev_over_SE = "
            f"(measured - formula)/SE. Runs: {_seeds(int(gt['seeds'].max()))} per density, N = "
            f"{int(gt['N'].min())} to {int(gt['N'].max())}.")


def mc_paragraph(mc: pd.DataFrame) -> str:
    z = mc["dev_over_SE"].abs()
    w = mc.loc[z.idxmax()]
    cases = mc.groupby(["dimension", "r", "beta"], sort=False).ngroups
    return (f"The HCS constants A, B, C of Eqs. (14)/(20) against a Monte Carlo over the collision rule "
            f"(reference.collide, {int(mc['samples'].iloc[0])} flux-weighted pairs from Eq. (10) per case, "
            f"{cases} cases): the largest |MC - exact| is {float(z.max()):.1f} standard errors "
            f"({w['constant']} at {int(w['dimension'])}D, r = {w['r']:g}, beta = {w['beta']:g}); the largest "
            f"relative standard error is {float((mc['standard_error'] / mc['exact'].abs()).max()):.1e}.")


def wp_theory_caption(tolerances, repeats) -> str:
    jit = ("heyoka's one-time JIT compilation falls in the first repeat and the median leaves it out"
           if repeats >= 3 else f"with {repeats} repeat{'s' if repeats > 1 else ''} the times include "
           f"heyoka's one-time JIT compilation")
    return (f"(a) the theory: largest relative error of T and R against the exact solution up to tau = 1e6 "
            f"(y) against wall time (x, median of {repeats}), for scipy's RK45, DOP853, LSODA, Radau and "
            f"heyoka at tolerances {max(tolerances):g} to {min(tolerances):g} ({jit}).")


def wp_simulation_caption(p) -> str:
    return (f"(b) the simulation: RMS relative deviation of the ensemble T(tau) from the theory up to "
            f"A tau = {p['a_tau']:g} (smooth disks, rho = {p['rho']:g}, r = {p['r']:g}) (y) against the "
            f"total wall time (x), as N times seeds grows; the dots are 1/sqrt(N seeds) scaled from the "
            f"smallest ensemble.")


def wp_tc_caption(p, tcw: pd.DataFrame) -> str:
    base = tcw["relative_to_t_c"].iloc[0]
    failed = tcw[~tcw["outcome"].str.startswith("reached")]
    s = (f"(c) the t_c model (2D, rho = {p['rho']:g}, r = {p['r']:g}, smooth, {_seeds(p['seeds'])}): the change "
         f"of T(tau) it introduces, the fraction of collisions it makes elastic and the collisions it saves "
         f"(y), against t_c (x), relative to the smallest t_c that completes, t_c = {base:g}, whose own "
         f"change is 0 by construction. Exact zeros are marked at the bottom axis.")
    if len(failed):
        s += " Did not complete: " + ", ".join(f"t_c = {r.contact_time:g} ({r.outcome})"
                                                for r in failed.itertuples()) + "."
    return s


def _engines_sentence(cross: pd.DataFrame, mc: pd.DataFrame) -> str:
    ev = cross[cross["check"].str.startswith("fast vs reference")]
    agree = bool((ev["first_mismatch"].astype(str) == "none").all()
                 and ev["energies_identical"].astype(str).isin(["True", "yes"]).all())
    cons = cross[cross["check"].str.startswith("energy conservation")]
    econs = float(cons["max rel. difference (time or energy)"].astype(float).max())
    zmax = float(mc["dev_over_SE"].abs().max())
    s = (f"In this report the fast and the reference engine {'agree' if agree else 'do NOT agree'} event for "
         f"event over {int(ev['collisions'].sum())} collisions in {len(ev)} scenes, elastic runs conserve "
         f"energy to {econs:.1e}, and the Monte Carlo over the collision rule gives A, B, C within "
         f"{zmax:.1f} standard errors of Eqs. (14)/(20).")
    if agree and zmax <= 4.5:
        s += (" The deviations above are thus not explained by the constants A, B, C (to the Monte Carlo's "
              "resolution) or by a difference between the engines. "
              "What the homogeneous-cooling ansatz of Eq. (10) (uncorrelated Maxwellians, molecular chaos) "
              "leaves out is measured in the sections 'What the Gaussian theory leaves out' (DSMC) and "
              "'The ladder'.")
    return s


def ladder_sentence(table: pd.DataFrame) -> str:
    """The attribution of the late-time T/R deviations of the ladder, counted over its rows."""
    if table is None or table.empty:
        return ""
    counts = table["rung"].value_counts()
    return (f"The ladder attributes the deviation of the event-driven late-time T/R from K in its "
            f"{len(table)} cases (system, r, beta) as follows: "
            + "; ".join(f"{rung}: {n}" for rung, n in counts.items()) + ".")


def discussion(dev, gt, hc, wp, sim, cross, mc, ladder_table=None) -> list[str]:
    out = [s for s in (smooth_rough_sentence(dev), se_sentence(dev)) if s]
    out.append(_engines_sentence(cross, mc))
    if ladder_sentence(ladder_table):
        out.append(ladder_sentence(ladder_table))
    s = large_systems_sentence(dev)
    if s:
        out.append(s)
    rel = np.abs(gt["g_measured"] / gt["g_formula"] - 1)
    zg = gt["dev_over_SE"].abs()
    out.append(f"The measured g(2a) agrees with Eqs. (23)/(24) within {_pct(float(rel.max()))} at every density "
               f"measured ({len(gt)} densities)" + (f"; the largest deviation is {float(zg.max()):.1f} standard errors"
                                                    if zg.notna().any() else "") + ".")
    fails = hc[~hc["passed"]]
    out.append(f"Every hard case run here passed ({len(hc)})." if fails.empty else
               f"Hard cases that failed: {', '.join(fails['case'])}.")
    ok = wp[wp["max_rel_error"] <= 1e-10]
    best = ok.groupby("method")["seconds"].min().sort_values()
    out.append("Cost of 1e-10 accuracy in the theory (two solves): " +
               (", ".join(f"{m} {s * 1e3:.1f} ms" for m, s in best.items()) if len(best) else
                "no method reached it at the tolerances run") + ".")
    a, b = sim["rms_rel_deviation"].iloc[0], sim["rms_rel_deviation"].iloc[-1]
    verb = "falls" if b < a else ("rises" if b > a else "stays")
    out.append(f"The RMS deviation of T from the theory {verb} from {a:.3g} to {b:.3g} as N x seeds grows "
               f"from {int(sim['N_times_seeds'].iloc[0])} to {int(sim['N_times_seeds'].iloc[-1])}, at "
               f"{sim['wall_seconds'].iloc[-1]:.3g} s of run time for the largest.")
    return out


# ---- what the Gaussian theory leaves out -----------------------------------------------------------
#: the quantities of the gap table, as the text names them
GAP_QUANTITIES = {"T": "T at A tau = {a:.3g}", "R": "R at A tau = {a:.3g}", "T/R late": "the late-time T/R against K",
                  "F late": "the late-time decay prefactor F (fit of Eq. 19) against Eq. (18)"}


def _case(r) -> str:
    return f"{r['system']} at r = {r['r']:g}, beta = {r['beta']:g}"


def gaussian_intro(systems: pd.DataFrame, left_out, rs, betas, late_samples, a_tau_max, a_tau_T) -> str:
    """systems: rows (system, dimension, N, volume_fraction, seeds_ED, seeds_DSMC)."""
    s = ("The theory assumes molecular chaos and uncorrelated Gaussian velocities and spins (Eq. 10). DSMC of "
         "the homogeneous Enskog-Boltzmann equation (engine 'dsmc', the same collision rule and the Enskog "
         "collision frequency with the scene's g(2a)) keeps molecular chaos exactly and drops only the "
         "Gaussian assumption, so DSMC - theory is the non-Gaussian part and ED - DSMC the part of the "
         "correlations and of the density (excluded volume beyond g(2a), clustering). Systems here: "
         + "; ".join(f"{r.system} (D = {r.dimension}, N = {r.N}, volume fraction {r.volume_fraction:g}, "
                     f"{_seeds(r.seeds_ED)} ED, {_seeds(r.seeds_DSMC)} DSMC)" for r in systems.itertuples())
         + f", at r = {', '.join(f'{x:g}' for x in rs)} and beta = {', '.join(f'{b:g}' for b in betas)}, to "
           f"A tau = {a_tau_max:g}. DSMC has the same N as ED (so finite-N effects are the same in both) and "
           f"more seeds, since it costs far less.")
    if left_out:
        s += (" Not in this section at this scale, to keep its cost: " + ", ".join(left_out) + ".")
    s += (f" Standard errors are over seeds; relative gaps a/b - 1 carry first-order propagated errors of both. "
          f"T and R are compared at the sample nearest A tau = {a_tau_T:g}; the late-time T/R and F are "
          f"per-seed means and fits over the last {late_samples} samples.")
    return s


def gaussian_gap_sentences(gaps: pd.DataFrame) -> list[str]:
    """One sentence per quantity of the gap table, over all its cases."""
    out = []
    for q, words in GAP_QUANTITIES.items():
        d = gaps[gaps["quantity"] == q]
        if d.empty:
            continue
        a = float(d["A_tau"].median())
        parts = []
        for col, what in (("DSMC_minus_theory", "the non-Gaussian part, DSMC/theory - 1"),
                          ("ED_minus_DSMC", "the part of correlations and density, ED/DSMC - 1")):
            v = d[col]
            i = v.abs().idxmax()
            big = d[d[f"{col}_z"].abs() > Z_FLAG]
            parts.append(f"{what}, lies between {_pct(float(v.min()))} and {_pct(float(v.max()))}; largest "
                         f"{_pct(float(v[i]))} +- {_pct(float(d.loc[i, col + '_se']))} ({_case(d.loc[i])}); more "
                         f"than {Z_FLAG:g} standard errors from zero in {len(big)} of {len(d)} cases"
                         + (f" ({', '.join(_case(r) for _, r in big.iterrows())})" if 0 < len(big) <= 6 else ""))
        out.append(f"{words.format(a=a)[0].upper()}{words.format(a=a)[1:]}: " + "; ".join(parts) + ".")
    return out


def gaussian_cumulant_sentences(cum: pd.DataFrame) -> list[str]:
    out = []
    for q in ("a20", "a02", "a11", "vw_alignment"):
        d = cum[cum["cumulant"] == q]
        if d.empty:
            continue
        g = float(d["gaussian"].iloc[0])
        i = d["DSMC_minus_gaussian"].abs().idxmax()
        j = d["ED_minus_DSMC"].abs().idxmax()
        sig = d[d["DSMC_minus_gaussian_z"].abs() > Z_FLAG]
        sig2 = d[d["ED_minus_DSMC_z"].abs() > Z_FLAG]
        out.append(f"Late-time {q} (Gaussian value {g:.4g}): DSMC - Gaussian lies between "
                   f"{float(d['DSMC_minus_gaussian'].min()):.4f} and {float(d['DSMC_minus_gaussian'].max()):.4f}, "
                   f"largest {float(d.loc[i, 'DSMC_minus_gaussian']):.4f} +- {float(d.loc[i, 'DSMC_se']):.4f} "
                   f"({_case(d.loc[i])}), more than {Z_FLAG:g} standard errors from zero in {len(sig)} of {len(d)} "
                   f"cases; ED - DSMC is largest at {_case(d.loc[j])}, {float(d.loc[j, 'ED_minus_DSMC']):.4f} +- "
                   f"{float(d.loc[j, 'ED_minus_DSMC_se']):.4f}, more than {Z_FLAG:g} standard errors in "
                   f"{len(sig2)} of {len(d)} cases.")
    return out


def gaussian_tr_caption(system, N, seeds_ed, seeds_dsmc, rs, betas) -> str:
    return (f"{system} (N = {N}, {_seeds(seeds_ed)} ED, {_seeds(seeds_dsmc)} DSMC): T / T_theory and R / R_theory "
            f"(y) against A tau (x) for r = {', '.join(f'{r:g}' for r in rs)} (columns) and beta = "
            f"{', '.join(f'{b:g}' for b in betas)} (colours); ED symbols with standard-error bars, DSMC lines with a "
            f"one-standard-error band, the theory (Eqs. 15/21, exact) at 1. Bottom: the late-time T/R over K "
            f"(y, left) and F over Eq. (18) (y, right) against beta (x), ED open, DSMC filled.")


def gaussian_cumulant_caption(system, dim, rs) -> str:
    qs = "a20, a02, a11" + (" and vw_alignment" if dim == 3 else "")
    return (f"{system}: the cumulants {qs} (y) against A tau (x), rows r = {', '.join(f'{r:g}' for r in rs)}; ED "
            f"symbols with standard-error bars, DSMC lines with a one-standard-error band; dashed: the value for "
            f"independent Maxwellians (0, and 1/3 for vw_alignment).")


def gaussian_distribution_caption(system, a_tau_last) -> str:
    return (f"{system}: speed and spin densities in thermal units (y, log) against x = v/sqrt(2 T) or "
            f"omega/sqrt(2 T_rot/I) (x) at the last sample (A tau about {a_tau_last:.3g}), seed 1 of each case; ED "
            f"symbols, DSMC lines, the Maxwellian black. Empty bins are not drawn.")


def wp_ratio_caption(p) -> str:
    return (f"(d) the late-time T/R of rough disks (2D, volume fraction {p['rho']:g}, r = {p['r']:g}, beta = "
            f"{p['beta']:g}, to A tau = {p['a_tau']:g}): its standard error over seeds (filled) and its deviation "
            f"from K (open), both relative to K (y), against the CPU seconds of the runs (x), for the event-driven "
            f"engine and DSMC as N x seeds grows. The deviation from K includes the non-Gaussian and the finite-N "
            f"parts, so it levels off where the standard error no longer hides them.")


def wp_ratio_sentence(df: pd.DataFrame) -> str:
    mins = df.groupby("engine")["rel_standard_error"].min()
    if len(mins) < 2 or not np.isfinite(mins).all():
        return "The work-precision of T/R needs ensembles of at least 2 seeds of both engines."
    target = float(mins.max())
    cost = {e: float(df[(df["engine"] == e) & (df["rel_standard_error"] <= target)]["cpu_seconds"].min())
            for e in ("ED", "DSMC")}
    big = df.loc[df.groupby("engine")["N_times_seeds"].idxmax()].set_index("engine")
    return (f"For a relative standard error of the late-time T/R of {target:.3g} (the smallest that both engines "
            f"reached here) the event-driven engine needed {cost['ED']:.3g} CPU seconds and DSMC "
            f"{cost['DSMC']:.3g} (a factor {cost['ED'] / cost['DSMC']:.3g}). At the largest N x seeds, T/R / K - 1 is "
            f"{_pct(float(big.loc['ED', 'rel_deviation_from_K']))} +- {_pct(float(big.loc['ED', 'rel_standard_error']))} "
            f"(ED) and {_pct(float(big.loc['DSMC', 'rel_deviation_from_K']))} +- "
            f"{_pct(float(big.loc['DSMC', 'rel_standard_error']))} (DSMC).")
