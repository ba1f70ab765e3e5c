"""The `roughgas` command: run scenes, solve the theory, show scenes.

Errors a user can cause (a bad scene, a missing file, an existing output folder) end with one
line on stderr that names the cause, and exit code 2.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from . import theory
from .api import default_scene_path
from ._version import __version__
from .core.initial import InvalidStateError
from .core.scene import SceneError, load_scene
from .engines import ENGINES, UnknownEngine, engine_class
from .runner import (CHECKPOINT, CheckpointError, InelasticCollapse, Interrupted, OutputError,
                     Runner, load_checkpoint)
from .core.trajectory import write_atomic


from .errors import UsageError


def theory_deviation(traj) -> dict:
    """Largest relative deviation of the sampled T and R from the theory (exact solver), over
    the samples after the first collision per particle (before it, a handful of collisions
    cannot represent an average)."""
    sc = traj.scene
    df = traj.samples[traj.samples["collisions_per_particle"] >= 1.0]
    if len(df) < 2:
        return {}
    th = theory.solve(sc.dimension, sc.restitution, sc.tangential_restitution, df["tau"].to_numpy(),
                      solver="exact", q=sc.q)
    out = {"T": float(np.max(np.abs(df["T"].to_numpy() / th["T"].to_numpy() - 1)))}
    mask = th["R"].to_numpy() > 0
    if mask.any():
        out["R"] = float(np.max(np.abs(df["R"].to_numpy()[mask] / th["R"].to_numpy()[mask] - 1)))
    return out


def _prepare_out(out: Path, force: bool):
    if out.exists() and not out.is_dir():
        raise UsageError(f"output folder {out} is a file")
    if out.exists() and any(out.iterdir()) and not force:
        raise UsageError(f"output folder {out} exists and is not empty; use --force to overwrite")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".roughgas-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise UsageError(f"cannot write to output folder {out}: {e.strerror or e}")


def _summary(traj, out: Path):
    m = traj.metadata
    dev = theory_deviation(traj)
    last = traj.samples.iloc[-1]
    if m.get("resumed"):
        n = m["collisions_this_part"]
        rate = n / m["run_seconds"] if m["run_seconds"] > 0 else math.inf
        timing = (f"{m['run_seconds']:.2f} s for the resumed part ({n} collisions, {rate:.3g} "
                  f"collisions/s; {m['counters']['collisions']} in all)")
    else:
        timing = f"{m['run_seconds']:.2f} s run + {m['compile_seconds']:.2f} s compile"
    print(f"{m['counters']['collisions']} collisions in {timing} "
          f"(stopped by {m['stopped_by']}); last sample: tau = {last['tau']:.4g}, "
          f"T = {last['T']:.4g}, R = {last['R']:.4g}")
    if dev:
        print("largest relative deviation from the theory (Eqs. 15/21, exact solver) after "
              "the first collision per particle: " + ", ".join(f"{k} {v:.3g}" for k, v in dev.items()))
    print(f"wrote {out / 'energies.csv'} and {out / 'run.json'}")


def _run_one(sc, out: Path, args, resume=None) -> int:
    if resume is None:
        write_atomic(out / "scene.toml", sc.to_toml())
    runner = Runner(sc, out, progress=(not args.quiet) and sys.stderr.isatty(),
                    checkpoint_every=args.checkpoint_every, engine=args.engine)
    try:
        traj = runner.run(resume)
    except Interrupted as e:
        print(f"roughgas: {e}", file=sys.stderr)
        return 130
    except InelasticCollapse as e:
        e.trajectory.write(out)
        raise
    traj.write(out)
    (out / CHECKPOINT).unlink(missing_ok=True)
    if not args.quiet:
        _summary(traj, out)
    return 0


def cmd_run(args) -> int:
    path = Path(args.scene) if args.scene else default_scene_path()
    sc = load_scene(path, args.set)
    out = Path(args.out) if args.out else Path("out") / path.stem
    engine_class(args.engine)
    _prepare_out(out, args.force)
    if not args.quiet:
        print(f"roughgas: {args.engine} engine, {sc.dimension}D, N = {sc.particles}, "
              f"volume fraction {sc.volume_fraction:g}, r = {sc.restitution:g}, "
              f"beta = {sc.tangential_restitution:g}, seed {sc.seed}"
              + (f", seeds {args.seeds}" if args.seeds else ""), file=sys.stderr)
    if args.seeds:
        from .ensemble import parse_seeds, run_ensemble
        seeds = parse_seeds(args.seeds)
        try:
            table = run_ensemble(sc, seeds, out, engine=args.engine, jobs=args.jobs,
                                 checkpoint_every=args.checkpoint_every)
        except (KeyboardInterrupt, Interrupted):
            print("roughgas: interrupted; every unfinished seed left a checkpoint: rerun the same "
                  "command with --force to finish them (finished seeds are kept)", file=sys.stderr)
            return 130
        if not args.quiet:
            print(f"{len(seeds)} seeds; wrote {out / 'ensemble.csv'} ({len(table)} sample times) "
                  f"and {out}/seed-<k>/")
        return 0
    return _run_one(sc, out, args)


def cmd_resume(args) -> int:
    out = Path(args.dir)
    try:
        ck = load_checkpoint(out)
    except CheckpointError as e:
        raise UsageError(str(e))
    args.engine = ck["engine"]
    return _run_one(ck["scene"], out, args, resume=ck)


def cmd_sweep(args) -> int:
    from .ensemble import load_sweep, run_sweep
    spec = load_sweep(args.sweep)
    out = Path(args.out or spec["out"] or (Path("out") / Path(args.sweep).stem))
    out.mkdir(parents=True, exist_ok=True)
    try:
        table = run_sweep(spec, out, jobs=args.jobs)
    except (KeyboardInterrupt, Interrupted):
        print("roughgas: interrupted; rerun the same sweep to finish it (finished points are "
              "skipped, interrupted ones resume from their checkpoints)", file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"{len(spec['points'])} points x {len(spec['seeds'])} seeds; wrote {out / 'results.csv'} "
              f"({len(table)} rows)")
    return 0


def cmd_theory(args) -> int:
    if not (args.tau_max > 0 and math.isfinite(args.tau_max)):
        raise UsageError(f"--tau-max must be a positive number, got {args.tau_max}")
    if args.points < 2:
        raise UsageError(f"--points must be at least 2, got {args.points}")
    tau_min = args.tau_min if args.tau_min is not None else min(1e-3, args.tau_max / 10)
    if not (0 < tau_min < args.tau_max):
        raise UsageError(f"--tau-min must be in (0, tau-max), got {tau_min}")
    tau = np.logspace(math.log10(tau_min), math.log10(args.tau_max), args.points)
    try:
        df = theory.solve(args.dim, args.r, args.beta, tau, solver=args.solver, rtol=args.rtol,
                          T0=args.T0, R0=args.R0, q=args.q, method=args.method)
    except ValueError as e:
        raise UsageError(str(e))
    sys.stdout.write(df.to_csv(index=False, float_format="%.17g"))
    return 0


def cmd_scene(args) -> int:
    sc = load_scene(args.scene, args.set)
    print(sc.to_toml(), end="")
    print("# effects: " + ", ".join(f"{k} = {v}" for k, v in sc.effects().as_dict().items()))
    print(f"# box length L = {sc.box_length:.10g}")
    return 0


def cmd_hard_cases(args) -> int:
    import pandas as pd
    from roughgas.verification.hard_cases import CASES, run_catalogue
    names = args.case or None
    for n in names or ():
        if n not in CASES:
            raise UsageError(f"unknown hard case {n!r}; known: {', '.join(CASES)}")
    df = run_catalogue(args.full, names)
    with pd.option_context("display.width", 200, "display.max_colwidth", 60):
        print(df[["case", "measured", "tolerance", "passed", "seconds"]].to_string(index=False))
    if not args.quiet:
        for _, r in df.iterrows():
            print(f"- {r.case}: {r.what}. {r.note}")
    return 0 if bool(df["passed"].all()) else 1


def cmd_bench(args) -> int:
    from .bench import main as bench_main
    return bench_main(args)


def cmd_report(args) -> int:
    from roughgas.verification.report import build_report
    build_report(args.scale, args.out, log=(lambda m: None) if args.quiet else
                 (lambda m: print(m, file=sys.stderr)), jobs=args.jobs)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="roughgas", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a scene (default: the small embedded scene)")
    r.add_argument("scene", nargs="?", help="scene TOML file (default: embedded default)")
    r.add_argument("--engine", choices=list(ENGINES), default="fast",
                   help="the engine (default: fast; reference: the slow, readable specification)")
    r.add_argument("--out", help="output folder (default: out/<scene name>)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene field, e.g. --set restitution=0.6 --set stop.temperature=1e-4")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.add_argument("--force", action="store_true", help="overwrite an existing output folder")
    r.add_argument("--seeds", help="an ensemble: seeds like 1-16 or 1,3,5-8, run in parallel processes")
    r.add_argument("--jobs", type=int, default=None, help="processes for --seeds (default: all cores)")
    r.add_argument("--checkpoint-every", type=float, default=None, metavar="C",
                   help="write DIR/checkpoint.npz every C collisions per particle")
    r.set_defaults(func=cmd_run)

    rs = sub.add_parser("resume", help="continue an interrupted run from DIR/checkpoint.npz")
    rs.add_argument("dir")
    rs.add_argument("--quiet", action="store_true")
    rs.add_argument("--checkpoint-every", type=float, default=None, metavar="C")
    rs.set_defaults(func=cmd_resume)

    sw = sub.add_parser("sweep", help="run a grid of scene fields with seeds; one tidy results.csv")
    sw.add_argument("sweep", help="sweep TOML file")
    sw.add_argument("--out")
    sw.add_argument("--jobs", type=int, default=None)
    sw.add_argument("--quiet", action="store_true")
    sw.set_defaults(func=cmd_sweep)

    t = sub.add_parser("theory", help="solve Eqs. (15)/(21); prints CSV tau,T,R")
    t.add_argument("--dim", type=int, choices=(2, 3), required=True)
    t.add_argument("--r", type=float, required=True, help="normal restitution")
    t.add_argument("--beta", type=float, required=True, help="tangential restitution")
    t.add_argument("--q", type=float, default=None, help="I/(m a^2) (default 1/2 in 2D, 2/5 in 3D)")
    t.add_argument("--tau-max", type=float, required=True)
    t.add_argument("--tau-min", type=float, default=None)
    t.add_argument("--points", type=int, default=200)
    t.add_argument("--solver", choices=("heyoka", "scipy", "exact"), default="heyoka")
    t.add_argument("--method", default="DOP853", help="scipy method (RK45, DOP853, LSODA, Radau, ...)")
    t.add_argument("--rtol", type=float, default=1e-12)
    t.add_argument("--T0", type=float, default=1.0)
    t.add_argument("--R0", type=float, default=0.0)
    t.set_defaults(func=cmd_theory)

    b = sub.add_parser("bench", help="collisions per second on fixed work (one JSON line per case)")
    b.add_argument("--engine", choices=list(ENGINES), default="fast")
    b.add_argument("--dim", type=int, choices=(2, 3))
    b.add_argument("--particles", type=int)
    b.add_argument("--volume-fraction", type=float, default=0.25)
    b.add_argument("--restitution", type=float, default=1.0)
    b.add_argument("--tangential-restitution", type=float, default=-1.0)
    b.add_argument("--collisions", type=int)
    b.add_argument("--contact-time", type=float, default=0.0, help="t_c of the t_c model (0: off)")
    b.add_argument("--observables", nargs="*", default=[], help="observables to sample, e.g. kurtosis")
    b.add_argument("--repeat", type=int, default=1, help="runs per case; the median is reported")
    b.add_argument("--json", action="store_true", help="print only the JSON lines")
    b.set_defaults(func=cmd_bench)

    rp = sub.add_parser("report", help="the verification report (report.md, report.html, figures)")
    rp.add_argument("--scale", choices=("quick", "paper", "smoke"), default="quick",
                    help="quick (default, < 15 min on 2 cores), paper (the paper's N), smoke (a test)")
    rp.add_argument("--out", default="report")
    rp.add_argument("--jobs", type=int, default=None)
    rp.add_argument("--quiet", action="store_true")
    rp.set_defaults(func=cmd_report)

    h = sub.add_parser("hard-cases", help="run the hard-case catalogue; prints a table")
    h.add_argument("--full", action="store_true", help="the full versions (minutes)")
    h.add_argument("--case", action="append", help="run only this case (repeatable)")
    h.add_argument("--quiet", action="store_true", help="only the table")
    h.set_defaults(func=cmd_hard_cases)

    s = sub.add_parser("scene", help="validate a scene and show it with its derived effects")
    s.add_argument("scene")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    s.set_defaults(func=cmd_scene)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError, InvalidStateError, UnknownEngine, OutputError) as e:
        print(f"roughgas: error: {e}", file=sys.stderr)
        return 2
    except InelasticCollapse as e:
        print(f"roughgas: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("roughgas: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
