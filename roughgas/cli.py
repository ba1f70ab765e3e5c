"""The `roughgas` command: run scenes, solve the theory, show scenes.

Errors a user can cause (a bad scene, a missing file, an existing output folder) end with one
line on stderr that names the cause, and exit code 2.
"""
from __future__ import annotations

import argparse
import contextlib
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

#: the largest --tau-max.  Beyond any run (at r = 0.99, beta = 0, T ~ 1e-13 there), and where
#: the solvers still finish in seconds: measured on 1000 points, the elastic rough cases
#: (r = 1, beta = 1) take 2-8 s with heyoka at 1e8, and ever longer beyond (heyoka ran for
#: minutes at 1e20 and fails near 1e30; scipy took 16 s at 1e8 for r = 0.9999, beta = 1)
TAU_MAX = 1e8
#: the most --points the theory prints (one CSV line each)
MAX_POINTS = 1_000_000
#: the most --jobs (processes)
MAX_JOBS = 1024
SCHEDULER_HELP = ("run the tasks on a dask cluster (roughgas.cluster): a scheduler address "
                  "(tcp://host:port), a scheduler file, or local:N, a local cluster of N worker "
                  "processes; needs pip install 'roughgas[distributed]'")


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors in one line, as every other error."""

    def error(self, message):
        self.exit(2, f"roughgas: error: {self.prog}: {message}\n")


def _count(text: str) -> int:
    """An integer option that may be written 200, 1e6 or 1_000_000."""
    try:
        v = float(text.replace("_", ""))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if not (math.isfinite(v) and v.is_integer()):
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}")
    return int(v)


def _check_jobs(jobs):
    if jobs is not None and not (1 <= jobs <= MAX_JOBS):
        raise UsageError(f"--jobs must be a number of processes from 1 to {MAX_JOBS}, got {jobs}")


def _check_scheduler(args, needs_seeds: bool = False):
    """--scheduler: a valid spec, not with --jobs (the cluster's workers are the processes)."""
    spec = getattr(args, "scheduler", None)
    if spec is None:
        return
    from .cluster import parse_scheduler
    parse_scheduler(spec)
    if args.jobs is not None:
        raise UsageError("--scheduler and --jobs exclude each other: the cluster's workers run the tasks")
    if needs_seeds and not args.seeds:
        raise UsageError("--scheduler runs ensembles: give --seeds (a single run runs here)")


@contextlib.contextmanager
def _executor(args):
    """The dask client of --scheduler (roughgas.cluster.connect), or None: local processes."""
    spec = getattr(args, "scheduler", None)
    if spec is None:
        yield None
        return
    from .cluster import connect
    with connect(spec) as client:
        yield client


def _check_checkpoint_every(c):
    if c is not None and not (math.isfinite(c) and c > 0):
        raise UsageError(f"--checkpoint-every must be a positive number of collisions per "
                         f"particle, got {c}")


def _elastic_floor(sc) -> float | None:
    """The temperature below which an elastic scene never cools (None if it dissipates): r = 1
    and beta = -1 (smooth) conserve T_tr; r = 1 and beta = +1 conserve T_tr + T_rot weighted
    by their degrees of freedom, T_tr >= D / (3 D - 3) (equipartition, starting from R = 0)."""
    if sc.restitution < 1.0 or abs(sc.tangential_restitution) < 1.0:
        return None
    if sc.tangential_restitution == -1.0:
        return 1.0
    D = sc.dimension
    return D / (3.0 * D - 3.0)


def unreachable_stop_warning(sc) -> str | None:
    """One line when the scene's temperature stop can never be reached."""
    floor = _elastic_floor(sc)
    if floor is None or sc.stop.temperature >= floor:
        return None
    return (f"roughgas: warning: stop.temperature = {sc.stop.temperature:g} is never reached: with "
            f"r = {sc.restitution:g} and beta = {sc.tangential_restitution:g} no energy is lost and "
            f"T stays >= {floor:.4g}; the run ends at stop.collisions_per_particle = "
            f"{sc.stop.collisions_per_particle:g} or stop.time = {sc.stop.time:g}")


def scene_theory(sc, tau):
    """The theory of a scene at the given tau: Eqs. (15)/(21) with the exact solver, or with
    Coulomb friction (a ``friction`` field) the friction theory with heyoka (the exact solver
    does not exist there)."""
    if sc.friction is not None:
        return theory.solve(sc.dimension, sc.restitution, sc.tangential_restitution, tau,
                            solver="heyoka", q=sc.q, friction=sc.friction)
    return theory.solve(sc.dimension, sc.restitution, sc.tangential_restitution, tau,
                        solver="exact", q=sc.q)


def scene_theory_name(sc) -> str:
    return ("the friction theory (theory.friction), heyoka" if sc.friction is not None
            else "Eqs. 15/21, exact solver")


def theory_deviation(traj) -> dict:
    """Largest relative deviation of the sampled T and R from the theory (exact solver; with
    friction heyoka), over the samples after the first collision per particle (before it, a
    handful of collisions cannot represent an average)."""
    sc = traj.scene
    df = traj.samples[traj.samples["collisions_per_particle"] >= 1.0]
    if len(df) < 2:
        return {}
    th = scene_theory(sc, df["tau"].to_numpy())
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
        print(f"largest relative deviation from the theory ({scene_theory_name(traj.scene)}) "
              "after the first collision per particle: " + ", ".join(f"{k} {v:.3g}" for k, v in dev.items()))
        line = instability_line(traj.scene)
        if line and m.get("engine") != "dsmc":
            print(line)
    if traj.distributions is not None:
        print(f"wrote {out / 'energies.csv'}, {out / 'distributions.csv'} and {out / 'run.json'}")
    else:
        print(f"wrote {out / 'energies.csv'} and {out / 'run.json'}")
    if traj.metadata.get("snapshots"):
        print(f"drew {len(traj.metadata['snapshots'])} snapshots in {out / 'snapshots'}")


def _write(traj, out: Path):
    try:
        traj.write(out)
    except OSError as e:
        ck = out / CHECKPOINT
        where = (f"the last checkpoint is {ck} (continue with 'roughgas resume {out}')"
                 if ck.exists() else "no checkpoint was written")
        raise OutputError(f"cannot write the results to {out}: {e.strerror or e}; {where}") from None


def _ensemble_folder(out: Path) -> bool:
    """An output folder that holds only an earlier ensemble (seed-<k>/ and ensemble.csv): the
    same command reuses what matches, and refuses what does not, seed by seed."""
    if not out.is_dir():
        return False
    for x in out.iterdir():
        if x.name == "ensemble.csv" or x.name.startswith("."):
            continue
        if not (x.is_dir() and x.name.startswith("seed-") and x.name[5:].isdigit()):
            return False
    return True


def _run_one(sc, out: Path, args, resume=None) -> int:
    if resume is None:
        write_atomic(out / "scene.toml", sc.to_toml())
    # resume: the checkpoint says whether the run takes distributions (the runner keeps them)
    runner = Runner(sc, out, progress=(not args.quiet) and sys.stderr.isatty(),
                    checkpoint_every=args.checkpoint_every, engine=args.engine,
                    distributions=resume is None and getattr(args, "distributions", False),
                    snapshots=None if resume is not None else _snapshot_taus(getattr(args, "snapshots", None)))
    try:
        traj = runner.run(resume)
    except Interrupted as e:
        print(f"roughgas: {e}", file=sys.stderr)
        return 130
    except InelasticCollapse as e:
        _write(e.trajectory, out)
        raise
    _write(traj, out)
    (out / CHECKPOINT).unlink(missing_ok=True)
    if not args.quiet:
        _summary(traj, out)
    return 0


def _snapshot_taus(value):
    """--snapshots: None (off), "" (the first sample, one per decade of tau, the last) or a
    comma-separated list of tau values (the first sample at or after each)."""
    if value is None:
        return None
    if value == "":
        return True
    try:
        taus = [float(x) for x in value.split(",") if x.strip()]
    except ValueError:
        raise UsageError(f"--snapshots takes tau values like 1,10,100, got {value!r}") from None
    if not taus or not all(math.isfinite(t) and t >= 0 for t in taus):
        raise UsageError(f"--snapshots takes tau values >= 0 like 1,10,100, got {value!r}")
    return taus


def _interrupted_line(e, what: str, again: str) -> str:
    done = len(getattr(e, "finished", ()))
    ck = len(getattr(e, "checkpointed", ()))
    total = getattr(e, "total", 0)
    counts = f"{done} of {total} {what} finished, {ck} checkpointed; " if total else ""
    return f"roughgas: interrupted; {counts}{again}"


def cmd_run(args) -> int:
    path = Path(args.scene) if args.scene else default_scene_path()
    _check_jobs(args.jobs)
    _check_scheduler(args, needs_seeds=True)
    _check_checkpoint_every(args.checkpoint_every)
    if args.distributions and args.seeds:
        raise UsageError("--distributions is for a single run, not with --seeds")
    if args.snapshots is not None and args.seeds:
        raise UsageError("--snapshots is for a single run, not with --seeds")
    if args.snapshots is not None and not getattr(engine_class(args.engine), "has_positions", True):
        raise UsageError(f"--snapshots: the {args.engine} engine has no positions to draw "
                         f"(use the fast or reference engine)")
    _snapshot_taus(args.snapshots)
    sc = load_scene(path, args.set)
    out = Path(args.out) if args.out else Path("out") / path.stem
    engine_class(args.engine)
    seeds = None
    if args.seeds:
        from .ensemble import parse_seeds
        seeds = parse_seeds(args.seeds)
    if args.scheduler is None:   # on a cluster the workers' memory counts (roughgas.cluster)
        import os
        from .memory import check
        runs = 1 if seeds is None else min(args.jobs or os.cpu_count() or 1, len(seeds))
        check(sc, args.engine, runs, "the ensemble" if seeds else "the run")
    # an earlier ensemble in the folder: reused seed by seed where it matches (run_ensemble
    # refuses, before anything runs, a seed folder of another scene unless --force)
    _prepare_out(out, args.force or (seeds is not None and _ensemble_folder(out)))
    if not args.quiet:
        print(f"roughgas: {args.engine} engine, {sc.dimension}D, N = {sc.particles}, "
              f"volume fraction {sc.volume_fraction:g}, r = {sc.restitution:g}, "
              f"beta = {sc.tangential_restitution:g}, seed {sc.seed}"
              + (f", seeds {args.seeds}" if args.seeds else ""), file=sys.stderr)
    warning = unreachable_stop_warning(sc)
    if warning:
        print(warning, file=sys.stderr)
    if seeds is not None:
        from .ensemble import run_ensemble
        try:
            with _executor(args) as client:
                table = run_ensemble(sc, seeds, out, engine=args.engine, jobs=args.jobs,
                                     executor=client, checkpoint_every=args.checkpoint_every,
                                     force=args.force, progress=(not args.quiet) and sys.stderr.isatty())
        except (KeyboardInterrupt, Interrupted) as e:
            print(_interrupted_line(e, "seeds", "rerun the same command to finish (finished seeds "
                                    "are kept, checkpointed ones resume)"), file=sys.stderr)
            return 130
        if not args.quiet:
            print(f"{len(seeds)} seeds; wrote {out / 'ensemble.csv'} ({len(table)} sample times "
                  f"that every seed reached) and {out}/seed-<k>/")
        return 0
    if args.force:
        # a rerun: the earlier results of this folder must not survive next to the new ones
        from .ensemble import RUN_FILES
        for name in RUN_FILES:
            (out / name).unlink(missing_ok=True)
        (out / "distributions.csv").unlink(missing_ok=True)
        if (out / "snapshots").is_dir():
            for p in (out / "snapshots").glob("sample-*.png"):
                p.unlink()
    return _run_one(sc, out, args)


def cmd_resume(args) -> int:
    out = Path(args.dir)
    _check_checkpoint_every(args.checkpoint_every)
    try:
        ck = load_checkpoint(out)
    except CheckpointError as e:
        raise UsageError(str(e))
    args.engine = ck["engine"]
    return _run_one(ck["scene"], out, args, resume=ck)


def cmd_sweep(args) -> int:
    from .ensemble import load_sweep, run_sweep
    _check_jobs(args.jobs)
    _check_scheduler(args)
    spec = load_sweep(args.sweep, force=args.force)
    out = Path(args.out or spec["out"] or (Path("out") / Path(args.sweep).stem))
    if out.exists() and not out.is_dir():
        raise UsageError(f"output folder {out} is a file")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"cannot write to output folder {out}: {e.strerror or e}")
    try:
        with _executor(args) as client:
            table = run_sweep(spec, out, executor=client, jobs=args.jobs,
                              progress=(not args.quiet) and sys.stderr.isatty())
    except (KeyboardInterrupt, Interrupted) as e:
        print(_interrupted_line(e, "runs", "rerun the same sweep to finish it (finished points "
                                "are kept, interrupted ones resume from their checkpoints)"),
              file=sys.stderr)
        return 130
    except UsageError:
        if created:
            _remove_empty(out)
        raise
    if not args.quiet:
        print(f"{len(spec['points'])} points x {len(spec['seeds'])} seeds; wrote {out / 'results.csv'} "
              f"({len(table)} rows)")
    return 0


def _remove_empty(folder: Path):
    try:
        folder.rmdir()
    except OSError:
        pass


def cmd_theory(args) -> int:
    if not (args.tau_max > 0 and math.isfinite(args.tau_max)):
        raise UsageError(f"--tau-max must be a positive number, got {args.tau_max}")
    if args.tau_max > TAU_MAX:
        raise UsageError(f"--tau-max must be at most {TAU_MAX:g} (every cooling gas has T < 1e-30 "
                         f"by then), got {args.tau_max:g}")
    if not 2 <= args.points <= MAX_POINTS:
        raise UsageError(f"--points must be from 2 to {MAX_POINTS}, got {args.points}")
    if not (args.rtol > 0 and math.isfinite(args.rtol)):
        raise UsageError(f"--rtol must be a positive number, got {args.rtol}")
    tau_min = args.tau_min if args.tau_min is not None else min(1e-3, args.tau_max / 10)
    if not (0 < tau_min < args.tau_max):
        raise UsageError(f"--tau-min must be in (0, tau-max), got {tau_min}")
    tau = np.logspace(math.log10(tau_min), math.log10(args.tau_max), args.points)
    if args.model == "sonine":
        if args.friction is not None:
            raise UsageError("--model sonine is the theory of constant tangential restitution; "
                             "--friction has a Gaussian theory only (leave out one of the two)")
        if args.solver == "exact":
            raise UsageError("--model sonine has no closed form: use --solver heyoka or scipy")
        from .theory import sonine
        try:
            df = sonine.solve(args.dim, args.r, args.beta, tau, solver=args.solver, rtol=args.rtol,
                              T0=args.T0, R0=args.R0, q=args.q, method=args.method)
        except ValueError as e:
            raise UsageError(str(e))
        sys.stdout.write(df.to_csv(index=False, float_format="%.17g"))
        return 0
    try:
        df = theory.solve(args.dim, args.r, args.beta, tau, solver=args.solver, rtol=args.rtol,
                          T0=args.T0, R0=args.R0, q=args.q, method=args.method,
                          friction=args.friction)
    except ValueError as e:
        raise UsageError(str(e))
    sys.stdout.write(df.to_csv(index=False, float_format="%.17g"))
    if args.friction is not None:
        # the cooling state on stderr: stdout stays the CSV tau,T,R
        sys.stderr.write(friction_line(args.dim, args.r, args.beta, args.friction, args.q) + "\n")
    return 0


def friction_line(dim, r, beta0, mu, q) -> str:
    """The cooling state of the friction theory in one line: T/R, F and the sliding fraction at
    the fixed point of R/T, or why there is none."""
    try:
        cs = theory.cooling_state(dim, r, beta0, mu, q)
    except theory.UndefinedQuantityError as e:
        return f"# cooling state (Coulomb friction, mu = {mu:g}): undefined ({e})"
    return (f"# cooling state (Coulomb friction, mu = {mu:g}, beta0 = {beta0:g}): T/R = {cs.K:.10g}, "
            f"decay rate F = {cs.F:.10g} (dT/dtau = -F T^(3/2)), sliding fraction "
            f"{cs.sliding_fraction:.6g}")


def instability_line(sc) -> str:
    """Where the box exceeds the critical size of the shear instability (theory.instability, an
    estimate), a line that says so: there the homogeneous theory is expected to fail at late
    times; '' otherwise (and for elastic or smooth-elastic scenes, where L_c is infinite)."""
    from .theory.instability import critical_length
    if sc.friction is not None:      # the estimate uses the constant-beta cooling rate
        return ""
    try:
        cs = critical_length(sc.dimension, sc.volume_fraction, sc.restitution, sc.tangential_restitution, sc.q)
    except (ValueError, ArithmeticError):
        return ""
    if not sc.box_length > cs.length:
        return ""
    return (f"note: the box (L = {sc.box_length:.3g}) exceeds the estimated critical size of the shear "
            f"instability (L_c = {cs.length:.3g}, roughgas.theory.instability): vortices and clusters grow "
            f"and the homogeneous theory fails at late times (observables flow_energy, density_contrast)")


def theory_lines(sc) -> list[str]:
    """The constants of the theory for a scene (A, B, C, K, F, alpha; a quantity the theory
    leaves undefined is shown with the reason) and the estimated cost of its run."""
    if sc.friction is not None:
        return [friction_line(sc.dimension, sc.restitution, sc.tangential_restitution,
                              sc.friction, sc.q), "# " + cost_line(sc)]
    c = theory.constants(sc.dimension, sc.restitution, sc.tangential_restitution, sc.q)
    parts = []
    for name in ("A", "B", "C", "K", "F", "alpha"):
        try:
            v = getattr(c, name)
            parts.append(f"{name} = {float(v):.6g}")
        except theory.UndefinedQuantityError as e:
            parts.append(f"{name} undefined ({e})")
    extra = instability_line(sc)
    return ["# theory (Eqs. 15/21): " + ", ".join(parts), "# " + cost_line(sc)] + (["# " + extra] if extra else [])


def estimated_collisions_per_particle(sc, points: int = 300) -> tuple[float, str]:
    """Collisions per particle to the first stop the theory reaches (exact solver), and which
    stop.  A particle collides at the Enskog rate nu_E = G T^(1/2) / 2, so with tau of
    :func:`theory.tau_from_t` (T(0) = 1) c(tau) = f * integral_0^tau T^(1/2) dtau', f = 1/2 in
    2D, 3/4 in 3D; integrated by the trapezoidal rule on a logarithmic grid."""
    tau_time = float(theory.tau_from_t(sc.dimension, sc.volume_fraction, sc.stop.time))
    clipped = tau_time > TAU_MAX
    tau_time = min(tau_time, TAU_MAX)
    taus = np.concatenate([[0.0], np.logspace(math.log10(min(1e-6, tau_time / 10)),
                                               math.log10(tau_time), points)])
    T = np.concatenate([[1.0], scene_theory(sc, taus[1:])["T"].to_numpy()])
    f = 0.5 if sc.dimension == 2 else 0.75
    y = f * np.sqrt(np.maximum(T, 0.0))
    c = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(taus))])
    ends = []
    hot = np.nonzero(T <= sc.stop.temperature)[0]
    if hot.size:
        ends.append((taus[hot[0]], c[hot[0]], "temperature"))
    many = np.nonzero(c >= sc.stop.collisions_per_particle)[0]
    if many.size:
        ends.append((taus[many[0]], sc.stop.collisions_per_particle, "collisions_per_particle"))
    ends.append((taus[-1], c[-1], "time beyond tau = 1e8" if clipped else "time"))
    _, cost, which = min(ends, key=lambda e: e[0])
    return float(cost), which


def cost_line(sc) -> str:
    c, which = estimated_collisions_per_particle(sc)
    n = c * sc.particles / 2.0
    about = "more than" if which.startswith("time beyond") else "about"
    return (f"estimated cost: {about} {c:.3g} collisions per particle ({n:.3g} collisions in all), "
            f"ended by stop.{which} (the theory's estimate, "
            f"{'heyoka' if sc.friction is not None else 'exact solver'})")


def cmd_scene(args) -> int:
    sc = load_scene(args.scene, args.set)
    print(sc.to_toml(), end="")
    print("# effects: " + ", ".join(f"{k} = {v}" for k, v in sc.effects().as_dict().items()))
    print(f"# box length L = {sc.box_length:.10g}")
    from .memory import describe
    for name in ("fast", "dsmc"):
        if name == "dsmc" and sc.contact_time > 0.0:
            continue
        print(f"# memory, {name} engine: {describe(sc, name)}")
    for line in theory_lines(sc):
        print(line)
    warning = unreachable_stop_warning(sc)
    if warning:
        print(warning, file=sys.stderr)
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
            for c in r.checks:
                print(f"    {'ok  ' if c['passed'] else 'FAIL'} {c['check']}: {c['measured']:.3g} "
                      f"{c['relation']} {c['tolerance']:.3g}  [{c['tolerance_source']}]")
    return 0 if bool(df["passed"].all()) else 1


def cmd_bench(args) -> int:
    from .bench import main as bench_main
    return bench_main(args)


def cmd_report(args) -> int:
    _check_jobs(args.jobs)
    _check_scheduler(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"report folder {out} is a file; give --out a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise UsageError(f"report folder {out}: {parent} is a file")
            break
    from roughgas.verification.report import build_report
    try:
        with _executor(args) as client:
            build_report(args.scale, args.out, log=(lambda m: None) if args.quiet else
                         (lambda m: print(m, file=sys.stderr)), jobs=args.jobs, force=args.force,
                         progress=(not args.quiet) and sys.stderr.isatty(), executor=client)
    except (KeyboardInterrupt, Interrupted) as e:
        print(_interrupted_line(e, "runs", "rerun the same command to continue (finished runs "
                                "are kept, interrupted ones resume from their checkpoints)"),
              file=sys.stderr)
        return 130
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="roughgas", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"roughgas {__version__}",
                   help="print the version and exit")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND",
                           help="what to do (roughgas COMMAND --help for its options)")
    jobs_help = "processes to run in parallel (default: all cores; 1: in this process)"

    r = sub.add_parser("run", help="run a scene (default: the small embedded scene)")
    r.add_argument("scene", nargs="?", help="scene TOML file (default: embedded default)")
    r.add_argument("--engine", choices=list(ENGINES), default="fast",
                   help="the engine (default: fast; reference: the slow, readable specification)")
    r.add_argument("--out", help="output folder (default: out/<scene name>)")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene field, e.g. --set restitution=0.6 --set stop.temperature=1e-4")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.add_argument("--force", action="store_true",
                   help="overwrite an existing output folder; with --seeds: rerun the seeds whose "
                        "stored runs differ from this scene, engine or code (matching ones are kept)")
    r.add_argument("--seeds", help="an ensemble: seeds like 1-16 or 1,3,5-8 (at most 10000), run in "
                                   "parallel processes; rerunning the same command reuses finished "
                                   "seeds and resumes checkpointed ones")
    r.add_argument("--jobs", type=_count, default=None, help=jobs_help + " (with --seeds)")
    r.add_argument("--scheduler", metavar="ADDRESS", help=SCHEDULER_HELP + " (with --seeds)")
    r.add_argument("--checkpoint-every", type=float, default=None, metavar="C",
                   help="write DIR/checkpoint.npz every C collisions per particle (C > 0)")
    r.add_argument("--distributions", action="store_true",
                   help="also write DIR/distributions.csv: the speed and spin distributions in "
                        "thermal units at the first sample, one per decade of tau and the last "
                        "(a resumed run keeps them)")
    r.add_argument("--snapshots", nargs="?", const="", default=None, metavar="TAUS",
                   help="draw the particles (DIR/snapshots/sample-K.png: speed and, in 2D, spin): "
                        "without a value at the first sample, one per decade of tau and the last; "
                        "or at the first sample at or after each tau of a list like 1,10,100")
    r.set_defaults(func=cmd_run)

    rs = sub.add_parser("resume", help="continue an interrupted run from DIR/checkpoint.npz")
    rs.add_argument("dir", help="the output folder of the interrupted run")
    rs.add_argument("--quiet", action="store_true", help="print nothing on success")
    rs.add_argument("--checkpoint-every", type=float, default=None, metavar="C",
                    help="write DIR/checkpoint.npz every C collisions per particle (C > 0)")
    rs.set_defaults(func=cmd_resume)

    sw = sub.add_parser("sweep", help="run a grid of scene fields with seeds; one tidy results.csv")
    sw.add_argument("sweep", help="sweep TOML file (see 'roughgas.ensemble.load_sweep')")
    sw.add_argument("--out", help="output folder (default: the sweep's 'out', else out/<sweep name>)")
    sw.add_argument("--jobs", type=_count, default=None, help=jobs_help)
    sw.add_argument("--scheduler", metavar="ADDRESS", help=SCHEDULER_HELP)
    sw.add_argument("--force", action="store_true",
                    help="rerun the points whose stored runs differ from the sweep's scene, engine "
                         "or code (without it they are refused; matching ones are always kept)")
    sw.add_argument("--quiet", action="store_true", help="print nothing on success")
    sw.set_defaults(func=cmd_sweep)

    t = sub.add_parser("theory", help="solve Eqs. (15)/(21), or with --friction the Coulomb-friction "
                                      "theory; prints CSV tau,T,R")
    t.add_argument("--dim", type=int, choices=(2, 3), required=True, help="dimension: 2 or 3")
    t.add_argument("--r", type=float, required=True, help="normal restitution")
    t.add_argument("--beta", type=float, required=True, help="tangential restitution")
    t.add_argument("--q", type=float, default=None, help="I/(m a^2) (default 1/2 in 2D, 2/5 in 3D)")
    t.add_argument("--tau-max", type=float, required=True,
                   help=f"the last tau (at most {TAU_MAX:g})")
    t.add_argument("--tau-min", type=float, default=None,
                   help="the first tau > 0 (default: min(1e-3, tau-max / 10))")
    t.add_argument("--points", type=_count, default=200,
                   help=f"number of tau values, log-spaced (2 to {MAX_POINTS}; default 200)")
    t.add_argument("--solver", choices=("heyoka", "scipy", "exact"), default="heyoka",
                   help="heyoka (default, Taylor integrator), scipy, or exact (closed form)")
    t.add_argument("--method", default="DOP853", help="scipy method (RK45, DOP853, LSODA, Radau, ...)")
    t.add_argument("--rtol", type=float, default=1e-12, help="relative tolerance of the integrators")
    t.add_argument("--T0", type=float, default=1.0, help="T_tr at tau = 0 (default 1)")
    t.add_argument("--R0", type=float, default=0.0, help="R = T_rot/T_tr at tau = 0 (default 0)")
    t.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="Coulomb friction coefficient mu >= 0 (inf allowed) of Walton's law, --beta "
                        "being beta0; prints its cooling state (T/R, decay rate F) on stderr")
    t.add_argument("--model", choices=("gaussian", "sonine"), default="gaussian",
                   help="gaussian (default: Eqs. 15/21, tau,T,R) or sonine (the first Sonine "
                        "approximation, roughgas.theory.sonine: tau,T,R,a20,a02,a11, and b in 3D)")
    t.set_defaults(func=cmd_theory)

    b = sub.add_parser("bench", help="collisions per second on fixed work (one JSON line per case)")
    b.add_argument("--engine", choices=list(ENGINES), default="fast", help="the engine (default: fast)")
    b.add_argument("--dim", type=int, choices=(2, 3), help="one case of this dimension (default 3)")
    b.add_argument("--particles", type=_count, help="one case with this N (default 10976)")
    b.add_argument("--volume-fraction", type=float, default=0.25, help="volume fraction (default 0.25)")
    b.add_argument("--restitution", type=float, default=1.0, help="normal restitution r (default 1)")
    b.add_argument("--tangential-restitution", type=float, default=-1.0,
                   help="tangential restitution beta (default -1)")
    b.add_argument("--collisions", type=_count, help="timed collisions of the case (default 10^6)")
    b.add_argument("--contact-time", type=float, default=0.0, help="t_c of the t_c model (0: off)")
    b.add_argument("--observables", nargs="*", default=[], help="observables to sample, e.g. kurtosis")
    b.add_argument("--friction", type=float, default=None, metavar="MU",
                   help="Coulomb friction mu of Walton's law (default: none, the paper's model)")
    b.add_argument("--repeat", type=_count, default=1, help="runs per case; the median is reported")
    b.add_argument("--json", action="store_true", help="print only the JSON lines")
    b.add_argument("--scaling", action="store_true",
                   help="collisions/s and bytes per particle against N (10^3 to 10^7), 2D and 3D at "
                        "volume fractions 0.01 and 0.25: a table and a PNG (roughgas.bench.scaling)")
    b.add_argument("--scaling-out", default="bench-scaling", metavar="DIR",
                   help="folder of the --scaling table (scaling.csv) and figure (scaling.png)")
    b.set_defaults(func=cmd_bench)

    rp = sub.add_parser("report", help="the verification report (report.md, report.html, figures)")
    rp.add_argument("--scale", choices=("quick", "paper", "smoke"), default="quick",
                    help="quick (default, < 15 min on 2 cores), paper (the paper's N), smoke (a test)")
    rp.add_argument("--out", default="report", help="output folder (default: report)")
    rp.add_argument("--jobs", type=_count, default=None, help=jobs_help)
    rp.add_argument("--scheduler", metavar="ADDRESS", help=SCHEDULER_HELP)
    rp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    rp.add_argument("--force", action="store_true",
                    help="rerun the kept runs of DIR/runs that another scene, engine or code "
                         "version wrote (without it they are refused)")
    rp.set_defaults(func=cmd_report)

    h = sub.add_parser("hard-cases", help="run the hard-case catalogue; prints a table")
    h.add_argument("--full", action="store_true", help="the full versions (minutes)")
    h.add_argument("--case", action="append", help="run only this case (repeatable)")
    h.add_argument("--quiet", action="store_true", help="only the table")
    h.set_defaults(func=cmd_hard_cases)

    s = sub.add_parser("scene", help="validate a scene and show it with its derived effects, the "
                                     "theory's constants and the estimated cost of its run")
    s.add_argument("scene", help="scene TOML file")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene field, e.g. --set restitution=0.6")
    s.set_defaults(func=cmd_scene)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (SceneError, UsageError, InvalidStateError, UnknownEngine, OutputError,
            CheckpointError) as e:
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
