"""Data: pure functions from finished runs (and the theory) to tables, cached on disk.

One abstraction: every table the report shows or speaks of is a function of the files of its
runs under ``DIR/runs`` (and of the theory, which is deterministic); :func:`cached` stores each
table as ``DIR/data/NAME.csv`` next to ``NAME.key``, a hash of everything it was computed from
(the bytes of its input files, its parameters and the source of this module), and reuses it only
when that hash matches exactly.  Nothing here runs a simulation, draws or words anything.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ... import theory
from ...core.trajectory import write_atomic
from ...ensemble import ensemble_table
from ...theory import asymptotics
from ...theory.solve import exact_state_at_s
from .plan import SCALES, SYSTEMS, WP_SIM, WP_TC

__all__ = ["cached", "input_files", "ensemble_tables", "wall_seconds", "theory_curves", "solver_spread",
           "fig1_data", "measured", "deviation_row", "deviation_table", "asymptotic_table", "contact_g_table",
           "wp_simulation_table", "wp_tc_table", "clock_curves", "systems_table", "eq25_line", "EARLY"]

#: the early, homogeneous window of A tau in which the deviation from the theory is measured
EARLY = (0.1, 10.0)
_SOURCE = Path(__file__).read_bytes()


# ---- the disk cache -------------------------------------------------------------------------------
def _key(name: str, inputs, params) -> str:
    h = hashlib.sha256(name.encode() + b"\0" + _SOURCE + b"\0" +
                       json.dumps(params, sort_keys=True, default=str).encode())
    for f in inputs:
        f = Path(f)
        h.update(str(f).encode() + b"\0")
        h.update(f.read_bytes() if f.exists() else b"<missing>")
    return h.hexdigest()


def cached(cache_dir: Path, name: str, fn, inputs=(), params=None) -> pd.DataFrame:
    """fn() as a table, stored in cache_dir/name.csv; reused only if the hash of its inputs,
    parameters and this module's source equals the stored one.  The table returned is always
    the one read back from the file, so a first and a later report say the same."""
    cache_dir = Path(cache_dir)
    csv, keyf = cache_dir / f"{name}.csv", cache_dir / f"{name}.key"
    key = _key(name, inputs, params)
    if not (csv.exists() and keyf.exists() and keyf.read_text().strip() == key):
        cache_dir.mkdir(parents=True, exist_ok=True)
        text = fn().to_csv(index=False, float_format="%.17g")
        write_atomic(csv, text)
        write_atomic(keyf, key + "\n")
    return pd.read_csv(csv)


def input_files(folders) -> list[Path]:
    """The energies.csv and run.json of every seed folder."""
    return [Path(f) / n for f in folders for n in ("energies.csv", "run.json")]


# ---- ensembles ------------------------------------------------------------------------------------
def ensemble_tables(plan, cache_dir: Path) -> dict:
    """Ensemble mean and standard error over seeds, per planned ensemble."""
    out = {}
    for key, e in plan.ensembles.items():
        folders = [t[1] for t in e.tasks]
        name = "ensemble_" + "_".join(str(k) for k in key).replace("/", "_")
        out[key] = cached(cache_dir, name, lambda fs=folders: ensemble_table(
            [pd.read_csv(Path(f) / "energies.csv") for f in fs]), inputs=input_files(folders))
    return out


def wall_seconds(folders) -> float:
    return sum(json.loads((Path(f) / "run.json").read_text())["wall_seconds"] for f in folders)


def measured(table: pd.DataFrame) -> pd.DataFrame:
    """Rows after the first collision per particle (before it the gas is not yet in the HCS)."""
    return table[(table["collisions_per_particle_mean"] >= 1.0) & (table["tau"] > 0)]


# ---- the theory -----------------------------------------------------------------------------------
SOLVER_NAMES = ("exact", "heyoka", "scipy")


def theory_curves(dim, r, beta, tau, rtol=1e-12) -> dict:
    """{solver: (T, R)} of the three solvers at the given tau."""
    out = {}
    for solver in SOLVER_NAMES:
        th = theory.solve(dim, r, beta, tau, solver=solver, rtol=rtol)
        out[solver] = (th["T"].to_numpy(), th["R"].to_numpy())
    return out


def solver_spread(curves) -> float:
    """Largest relative difference of heyoka and scipy from the exact solution, T and R."""
    worst = 0.0
    T0, R0 = curves["exact"]
    for s in SOLVER_NAMES[1:]:
        T, R = curves[s]
        for a, e in ((T, T0), (R, R0)):
            m = e != 0
            if m.any():
                worst = max(worst, float(np.max(np.abs(a[m] / e[m] - 1))))
    return worst


def fig1_data(r: float = 0.99):
    """F and F sqrt(K) against beta (Eqs. 17-19, 22) per dimension, and their maxima."""
    b = np.linspace(-1, 1, 401)
    curves, rows = {}, []
    for dim in (2, 3):
        curves[dim] = asymptotics.fig1_curves(dim, r, b)
        for which, col in (("tr", "F"), ("rot", "F_sqrtK")):
            bm = asymptotics.beta_max(dim, r, which)
            c = theory.constants(dim, r, bm)
            rows.append(dict(dimension=dim, quantity=col, beta_max=bm,
                             value=c.F if which == "tr" else c.F_sqrtK))
    return b, curves, pd.DataFrame(rows)


def clock_curves(dim, r, beta, cmax, n=200):
    """Theory T, R against collisions per particle c = s/2 (2D) or 3s/4 (3D)."""
    c = theory.constants(dim, r, beta)
    coll = np.linspace(0, cmax, n)
    T, R = exact_state_at_s(c, 1.0, 0.0, coll * (2.0 if dim == 2 else 4.0 / 3.0))
    return coll, np.asarray(T), np.asarray(R)


# ---- deviations from the theory -------------------------------------------------------------------
def _z(mean, th, sem):
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (mean - th) / sem
    return np.where(np.isfinite(z), z, np.nan)


def _nanmax(a):
    a = np.asarray(a, float)
    return float(np.nanmax(a)) if np.isfinite(a).any() else math.nan


def _nanmin(a):
    a = np.asarray(a, float)
    return float(np.nanmin(a)) if np.isfinite(a).any() else math.nan


def deviation_row(dim, name, N, r, beta, table):
    """Relative deviations of the ensemble T, R from the exact theory and the same in standard
    errors of the ensemble mean, z = (mean - theory) / SE."""
    c = theory.constants(dim, r, beta)
    tab = measured(table)
    th = theory.solve(dim, r, beta, tab["tau"].to_numpy(), solver="exact")
    Tm, Rm = tab["T_mean"].to_numpy(), tab["R_mean"].to_numpy()
    Tt, Rt = th["T"].to_numpy(), th["R"].to_numpy()
    dT = Tm / Tt - 1
    zT = _z(Tm, Tt, tab["T_sem"].to_numpy())
    with np.errstate(divide="ignore", invalid="ignore"):
        dR = Rm / Rt - 1 if beta > -1 else np.zeros_like(dT)
    zR = _z(Rm, Rt, tab["R_sem"].to_numpy()) if beta > -1 else np.full_like(dT, np.nan)
    at = c.A * tab["tau"].to_numpy()
    early = (at >= EARLY[0]) & (at <= EARLY[1])
    away = np.flatnonzero(np.abs(dT) > 0.1)
    e = early.any()
    return dict(system=name, N=int(N), r=r, beta=beta, seeds=int(table["seeds"].max()),
                T_dev_early=float(np.max(np.abs(dT[early]))) if e else math.nan,
                R_dev_early=float(np.max(np.abs(dR[early]))) if e else math.nan,
                T_dev_all=float(np.max(np.abs(dT))) if len(dT) else math.nan,
                T_dev_over_SE_early_min=_nanmin(zT[early]) if e else math.nan,
                T_dev_over_SE_early_max=_nanmax(zT[early]) if e else math.nan,
                R_max_abs_dev_over_SE_early=_nanmax(np.abs(zR[early])) if e else math.nan,
                T_max_abs_dev_over_SE_all=_nanmax(np.abs(zT)),
                A_tau_max=float(at.max()) if len(at) else math.nan,
                departs_at_A_tau=float(at[away[0]]) if len(away) else math.nan)


def deviation_table(plan, tables) -> pd.DataFrame:
    """One row per cooling ensemble of Figs. 2-7, then the Fig. 9 ensembles."""
    rows = []
    for key, e in plan.ensembles.items():
        if key[0] != "fig9":
            rows.append(deviation_row(e.dim, e.system, e.N, e.r, e.beta, tables[key]))
    for key, e in plan.ensembles.items():
        if key[0] == "fig9":
            rows.append(deviation_row(e.dim, e.system, e.N, e.r, e.beta, tables[key]))
    return pd.DataFrame(rows)


def asymptotic_table(plan, tables) -> pd.DataFrame:
    rows = []
    for key, table in tables.items():
        name, r, beta, _ = key
        if beta == -1.0 or name.startswith("2d_large") or name == "3d_dense":
            continue
        dim = plan.ensembles[key].dim
        c = theory.constants(dim, r, beta)
        late = table[(table["collisions_per_particle_mean"] >= 1) & (table["T_mean"] > 0)].iloc[-5:]
        if len(late) < 3:
            continue
        ratio = float(np.mean(late["T_mean"] / late["R_mean"]))
        # T^(-1/2) = (F/2)(tau + tau_s) once T/R = K (Eq. 19)
        slope = np.polyfit(late["tau"], late["T_mean"] ** -0.5, 1)[0]
        th = theory.solve(dim, r, beta, late["tau"].to_numpy(), solver="exact")
        th_ratio = float(np.mean(th["T"] / th["R"]))
        rows.append(dict(system=plan.ensembles[key].system, r=r, beta=beta, T_over_R_late=ratio,
                         theory_T_over_R_same_tau=th_ratio, K_theory=c.K,
                         F_fit=2 * slope, F_theory=c.F, A_tau_last=float(c.A * late["tau"].iloc[-1])))
    return pd.DataFrame(rows)


# ---- g(2a) ----------------------------------------------------------------------------------------
def contact_g_table(meta) -> pd.DataFrame:
    """g(2a) from the collision rate nu of elastic smooth runs: nu = g(2a) nu_E(g = 1)."""
    by = {}
    for dim, rho, N, folder in meta:
        m = json.loads((Path(folder) / "run.json").read_text())
        by.setdefault((dim, rho, N), []).append(2 * m["counters"]["collisions"] / (N * m["final_time"]))
    rows = []
    for (dim, rho, N), nus in by.items():
        nu = float(np.mean(nus))
        se = float(np.std(nus, ddof=1) / math.sqrt(len(nus))) if len(nus) > 1 else math.nan
        g_formula = theory.contact_g(dim, rho)
        nu_E = theory.time_scale(dim, rho) / 2
        g_meas = nu / (nu_E / g_formula)
        g_se = se / (nu_E / g_formula) if math.isfinite(se) else math.nan
        rows.append(dict(dimension=dim, volume_fraction=rho, N=N, seeds=len(nus), g_measured=g_meas,
                         g_standard_error=g_se, g_formula=g_formula,
                         dev_over_SE=(g_meas - g_formula) / g_se if g_se and math.isfinite(g_se) else math.nan,
                         equation="(23)" if dim == 2 else "(24)", nu_over_nu_E=nu / nu_E))
    return pd.DataFrame(rows)


# ---- work-precision of the simulation and of the t_c model ----------------------------------------
def wp_simulation_table(wp_plan) -> pd.DataFrame:
    """RMS relative deviation of the ensemble T from the theory, against cost."""
    p, rows = WP_SIM, []
    for N, seeds, tasks, _folder in wp_plan:
        folders = [t[1] for t in tasks]
        table = ensemble_table([pd.read_csv(Path(f) / "energies.csv") for f in folders])
        tab = measured(table)
        th = theory.solve(p["dim"], p["r"], p["beta"], tab["tau"].to_numpy(), solver="exact")["T"].to_numpy()
        rms = float(np.sqrt(np.mean((tab["T_mean"].to_numpy() / th - 1) ** 2)))
        rows.append(dict(N=int(N), seeds=int(seeds), N_times_seeds=int(N * seeds), rms_rel_deviation=rms,
                         wall_seconds=wall_seconds(folders)))
    return pd.DataFrame(rows)


def wp_tc_table(tc_plan, outcomes: dict) -> pd.DataFrame:
    """Per t_c: how the runs ended, collisions, the fraction made elastic by t_c, and the change of
    T and of the collision count against the smallest t_c that completes (0 for that t_c itself,
    by construction)."""
    rows, tables = [], {}
    for tc, tasks, _folder in tc_plan:
        if outcomes[tc] != "completed":
            rows.append(dict(contact_time=tc, outcome=outcomes[tc], collisions=math.nan,
                             elastic_fraction=math.nan, max_rel_change_of_T=math.nan))
            continue
        folders = [t[1] for t in tasks]
        tables[tc] = ensemble_table([pd.read_csv(Path(f) / "energies.csv") for f in folders])
        m = [json.loads((Path(f) / "run.json").read_text())["counters"] for f in folders]
        coll = sum(x["collisions"] for x in m)
        rows.append(dict(contact_time=tc, outcome=f"reached A tau = {WP_TC['a_tau']:g}", collisions=coll,
                         elastic_fraction=sum(x["elastic_by_contact_time"] for x in m) / coll,
                         max_rel_change_of_T=math.nan))
    df = pd.DataFrame(rows)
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
    return df


# ---- the systems ----------------------------------------------------------------------------------
def systems_table(plan) -> pd.DataFrame:
    """N, volume fraction and seeds per system at this scale, next to the paper scale's N."""
    paper, S, rows = SCALES["paper"], plan.S, []
    for name in SYSTEMS:
        if name not in S:      # a paper system this scale leaves out: shown, with the paper's N
            dim, Np, rho, _, _ = paper[name]
            rows.append(dict(system=name, dimension=dim, N="not run", N_paper=Np, volume_fraction=rho,
                             seeds=0, beta="", r=""))
            continue
        dim, N, rho, seeds, betas = S[name]
        rows.append(dict(system=name, dimension=dim, N=N, N_paper=paper[name][1], volume_fraction=rho,
                         seeds=seeds, beta=", ".join(f"{b:g}" for b in betas), r="0.99"))
    dim, N, rho, _, _ = S["3d_medium"]
    rs = sorted({k[1] for k in plan.ensembles if k[0] == "fig9"})
    rows.append(dict(system="3d_medium_fig9", dimension=dim, N=N, N_paper=paper["3d_medium"][1],
                     volume_fraction=rho, seeds=S["fig9_seeds"], beta="-0.9",
                     r=", ".join(f"{r:g}" for r in rs)))
    return pd.DataFrame(rows)


def eq25_line(c, a0: float = 10.0, a_range=(1.0, 4.0), n: int = 20):
    """R A/B ~ tau^-alpha of Eq. (25) through the exact theory at A tau = a0: (A tau, R A/B, alpha)."""
    R0 = float(theory.solve(3, c.r, c.beta, [a0 / c.A], solver="exact")["R"].iloc[0]) * c.A / c.B
    xs = np.logspace(*a_range, n)
    return xs, R0 * (xs / a0) ** (-c.alpha), c.alpha


# ---- what the Gaussian theory leaves out (DSMC and the event-driven engine) -----------------------
#: the late window: the last LATE_SAMPLES sample times every seed reached
LATE_SAMPLES = 5
#: T and R are compared at the sample nearest this A tau (the end of the early window)
GAUSS_A_TAU = EARLY[1]
ENGINE_NAMES = {"fast": "ED", "dsmc": "DSMC"}


def seed_frames(folders) -> list[pd.DataFrame]:
    """energies.csv of every seed, cut to the sample times they all reached (checked equal)."""
    frames = [pd.read_csv(Path(f) / "energies.csv") for f in folders]
    n = min(len(f) for f in frames)
    t = frames[0]["t"].to_numpy()[:n]
    for f in frames[1:]:
        if not np.array_equal(f["t"].to_numpy()[:n], t):
            raise ValueError("the seeds of an ensemble must share their sample times")
    return [f.iloc[:n].reset_index(drop=True) for f in frames]


def _mean_sem(a, axis=0):
    a = np.asarray(a, float)
    m = a.shape[axis]
    with np.errstate(invalid="ignore"):
        mean = np.mean(a, axis=axis)
        sem = np.std(a, axis=axis, ddof=1) / math.sqrt(m) if m > 1 else np.full_like(mean, math.nan)
    return mean, sem


def gaussian_inputs(plan) -> list[Path]:
    return input_files(t[1] for e in plan.gaussian.values() for t in e.tasks)


def _cumulant_names(dim):
    return ["a20", "a02", "a11"] + (["vw_alignment"] if dim == 3 else [])


def gaussian_value(name: str) -> float:
    """The value of a cumulant for independent Maxwellians (Eq. 10): 0, and 1/3 for vw_alignment."""
    return 1.0 / 3.0 if name == "vw_alignment" else 0.0


def gaussian_curves(plan) -> pd.DataFrame:
    """Ensemble mean and standard error over seeds of T, R and the cumulants at every common
    sample, per (system, r, beta, engine), with the theory's value (T, R of Eqs. 15/21 solved
    exactly; the Gaussian value of each cumulant)."""
    rows = []
    for (name, r, beta, engine), e in plan.gaussian.items():
        frames = seed_frames([t[1] for t in e.tasks])
        tau = frames[0]["tau"].to_numpy()
        c = theory.constants(e.dim, r, beta)
        th = theory.solve(e.dim, r, beta, tau, solver="exact")
        for q in ("T", "R", *_cumulant_names(e.dim)):
            mean, sem = _mean_sem([f[q].to_numpy(float) for f in frames])
            ref = th[q].to_numpy() if q in ("T", "R") else np.full(len(tau), gaussian_value(q))
            rows.append(pd.DataFrame(dict(system=name, dimension=e.dim, N=e.N, r=r, beta=beta,
                                          engine=ENGINE_NAMES[engine], seeds=len(frames), quantity=q,
                                          t=frames[0]["t"], tau=tau, A_tau=c.A * tau, mean=mean, sem=sem,
                                          theory=ref)))
    return pd.concat(rows, ignore_index=True)


def _per_seed_late(frames, dim, r, beta):
    """Per seed: T/R averaged over the late window and F from a fit of T^(-1/2) = (F/2)(tau + tau_s)
    over it (Eq. 19)."""
    ratio, F = [], []
    for f in frames:
        late = f.iloc[-LATE_SAMPLES:]
        ratio.append(float(np.mean(late["T"] / late["R"])))
        F.append(2.0 * float(np.polyfit(late["tau"], late["T"] ** -0.5, 1)[0]))
    return np.array(ratio), np.array(F)


def _gap(a, sa, b, sb):
    """a/b - 1 and its standard error (independent a, b; first-order propagation)."""
    g = a / b - 1.0
    se = math.sqrt((sa / b) ** 2 + (a * sb / b ** 2) ** 2) if math.isfinite(sb) else abs(sa / b)
    return g, se


def gaussian_gap_table(plan) -> pd.DataFrame:
    """Per (system, r, beta) and quantity: the theory, the DSMC and the ED ensemble (mean and
    standard error over seeds), the non-Gaussian part DSMC/theory - 1 and the part of the
    correlations and density ED/DSMC - 1, each with its standard error and in standard errors (z).
    Quantities: T and R at the sample nearest A tau = 10, the late-time T/R against K
    (Eqs. 17/22) and the late-time decay prefactor F (Eq. 19 fit) against F of Eq. 18."""
    rows = []
    keys = sorted({k[:3] for k in plan.gaussian}, key=lambda k: (SYSTEMS.index(k[0]), k[1], k[2]))
    for name, r, beta in keys:
        eds, dss = plan.gaussian[(name, r, beta, "fast")], plan.gaussian[(name, r, beta, "dsmc")]
        dim = eds.dim
        c = theory.constants(dim, r, beta)
        fr = {k: seed_frames([t[1] for t in e.tasks]) for k, e in (("ED", eds), ("DSMC", dss))}
        n = min(len(fr["ED"][0]), len(fr["DSMC"][0]))
        fr = {k: [f.iloc[:n] for f in v] for k, v in fr.items()}
        tau = fr["ED"][0]["tau"].to_numpy()
        if not np.array_equal(tau, fr["DSMC"][0]["tau"].to_numpy()):
            raise ValueError("DSMC and ED ensembles must share their sample times")
        i = int(np.argmin(np.abs(np.log(np.maximum(c.A * tau, 1e-300) / GAUSS_A_TAU))))
        th = theory.solve(dim, r, beta, [tau[i]], solver="exact")
        vals = {}
        for k, frames in fr.items():
            late_ratio, late_F = _per_seed_late(frames, dim, r, beta)
            vals[k] = {"T": _mean_sem([f["T"].iloc[i] for f in frames]),
                       "R": _mean_sem([f["R"].iloc[i] for f in frames]),
                       "T/R late": _mean_sem(late_ratio), "F late": _mean_sem(late_F)}
        refs = {"T": float(th["T"].iloc[0]), "R": float(th["R"].iloc[0]), "T/R late": c.K, "F late": c.F}
        for q, ref in refs.items():
            (m_e, s_e), (m_d, s_d) = vals["ED"][q], vals["DSMC"][q]
            ng, ng_se = _gap(float(m_d), float(s_d), ref, math.nan)
            co, co_se = _gap(float(m_e), float(s_e), float(m_d), float(s_d))
            rows.append(dict(system=name, dimension=dim, N=eds.N, r=r, beta=beta, quantity=q,
                             A_tau=float(c.A * (tau[i] if q in ("T", "R") else tau[-1])),
                             seeds_ED=eds.seeds, seeds_DSMC=dss.seeds, theory=ref,
                             DSMC=float(m_d), DSMC_se=float(s_d), ED=float(m_e), ED_se=float(s_e),
                             DSMC_minus_theory=ng, DSMC_minus_theory_se=ng_se,
                             DSMC_minus_theory_z=ng / ng_se if ng_se > 0 else math.nan,
                             ED_minus_DSMC=co, ED_minus_DSMC_se=co_se,
                             ED_minus_DSMC_z=co / co_se if co_se > 0 else math.nan))
    return pd.DataFrame(rows)


def gaussian_cumulant_table(plan) -> pd.DataFrame:
    """Per (system, r, beta) and cumulant: its late-time value (mean over the late window per
    seed, then mean and standard error over seeds) for DSMC and ED, the Gaussian value, and the
    differences DSMC - Gaussian and ED - DSMC with standard errors."""
    rows = []
    keys = sorted({k[:3] for k in plan.gaussian}, key=lambda k: (SYSTEMS.index(k[0]), k[1], k[2]))
    for name, r, beta in keys:
        v = {}
        for engine in ("fast", "dsmc"):
            e = plan.gaussian[(name, r, beta, engine)]
            frames = seed_frames([t[1] for t in e.tasks])
            v[ENGINE_NAMES[engine]] = {q: _mean_sem([float(np.mean(f[q].iloc[-LATE_SAMPLES:])) for f in frames])
                                       for q in _cumulant_names(e.dim)}
        for q in _cumulant_names(e.dim):
            (m_e, s_e), (m_d, s_d) = v["ED"][q], v["DSMC"][q]
            g = gaussian_value(q)
            co_se = math.sqrt(s_e ** 2 + s_d ** 2)
            rows.append(dict(system=name, dimension=e.dim, r=r, beta=beta, cumulant=q, gaussian=g,
                             DSMC=float(m_d), DSMC_se=float(s_d), ED=float(m_e), ED_se=float(s_e),
                             DSMC_minus_gaussian=float(m_d) - g,
                             DSMC_minus_gaussian_z=(float(m_d) - g) / float(s_d) if s_d > 0 else math.nan,
                             ED_minus_DSMC=float(m_e - m_d), ED_minus_DSMC_se=co_se,
                             ED_minus_DSMC_z=float(m_e - m_d) / co_se if co_se > 0 else math.nan))
    return pd.DataFrame(rows)


def maxwellian(x, k: int):
    """The density of |u| / sqrt(2 s^2) for u Gaussian with k components of variance s^2:
    2 x^(k-1) exp(-x^2) / Gamma(k/2) (speed: k = D; spin: k = 2D - 3)."""
    x = np.asarray(x, float)
    return 2.0 * x ** (k - 1) * np.exp(-x * x) / math.gamma(k / 2.0)


def gaussian_distributions(plan) -> pd.DataFrame:
    """The last distribution sample of seed 1 of every Gaussian-section ensemble
    (distributions.csv), with the Maxwellian at the bin centres."""
    rows = []
    for (name, r, beta, engine), e in plan.gaussian.items():
        d = pd.read_csv(Path(e.tasks[0][1]) / "distributions.csv")
        d = d[d["t"] == d["t"].max()].copy()
        k = np.where(d["quantity"] == "v", e.dim, 2 * e.dim - 3)
        d["maxwellian"] = [float(maxwellian(x, kk)) for x, kk in zip(d["x"], k)]
        d["A_tau"] = theory.constants(e.dim, r, beta).A * d["tau"]
        for col, val in (("system", name), ("dimension", e.dim), ("r", r), ("beta", beta),
                         ("engine", ENGINE_NAMES[engine])):
            d[col] = val
        rows.append(d)
    return pd.concat(rows, ignore_index=True)


def distribution_inputs(plan) -> list[Path]:
    return [Path(e.tasks[0][1]) / n for e in plan.gaussian.values() for n in ("distributions.csv", "run.json")]


def wp_ratio_table(wp_plan) -> pd.DataFrame:
    """Per engine, N and seeds: the late-time T/R (mean over seeds of the late-window mean), its
    standard error over seeds, both relative to K, and the CPU seconds of the runs."""
    from .plan import WP_RATIO
    p, rows = WP_RATIO, []
    c = theory.constants(p["dim"], p["r"], p["beta"])
    for engine, N, seeds, tasks, _folder in wp_plan:
        folders = [t[1] for t in tasks]
        ratio, _ = _per_seed_late(seed_frames(folders), p["dim"], p["r"], p["beta"])
        m, s = _mean_sem(ratio)
        rows.append(dict(engine=ENGINE_NAMES[engine], N=int(N), seeds=int(seeds), N_times_seeds=int(N * seeds),
                         T_over_R_late=float(m), rel_standard_error=float(s) / c.K,
                         rel_deviation_from_K=float(m) / c.K - 1.0, K=c.K, cpu_seconds=wall_seconds(folders)))
    return pd.DataFrame(rows)
