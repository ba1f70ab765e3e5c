"""`roughgas bench`: collisions per second of the engines on fixed work.

Each case runs in a fresh process (so that its peak resident memory is its own): the scene's
equilibrated fluid is prepared first (not timed), then a fixed number of collisions is timed.
One JSON line per case with the keys
``dimension, particles, volume_fraction, restitution, tangential_restitution, collisions,
seconds, collisions_per_second, peak_rss_bytes, compile_seconds`` (plus ``engine``,
``state_bytes_per_particle``, the bytes of every array of the engine's state, event queue included,
per particle, the engine's event counters, and ``seconds_per_sample``, the median time of one
sample of T, R and the observables asked for).  A case with the t_c model or with observables
also carries ``contact_time`` or ``observables``, so that the cost of each compile-time effect
can be read off against the case without it: rotation (the rough case), the t_c model, an
observable (which costs nothing in the event loop, only at the samples).  Timings are noisy:
compare ratios measured in one run, and repeat (``--repeat``) to get a median.  A fast case
times its collisions in CHUNKS pieces and also reports ``collisions_per_second_chunk_median``,
the median rate of the pieces of all its runs, which a few seconds of interference move less
than the rate of the whole (not under ``--json``).  ``--engine dsmc`` without ``--dim`` or
``--particles`` runs :data:`DSMC_CASES` (same JSON keys).

``roughgas bench --scaling [--dim D] [--scaling-out DIR]`` (:func:`scaling`): the cost of a
collision and the memory per particle of the fast engine against N, elastic and smooth, for N in
:data:`SCALING_SIZES` (10^3 to 10^7) on the curves of :data:`SCALING_GRID` (2D and 3D at volume
fractions 0.01 and 0.25; ``--dim`` keeps one dimension).  Each point is a fresh process (as
every case), :data:`SCALING_REPEATS` runs at small N and one at 10^6 and 10^7, the median
reported.  The equilibration is 10 collisions per particle but at most
:data:`SCALING_EQUILIBRATION_SECONDS` of work at the rate of the point before it on its curve
(at N = 10^7 ten per particle would cost minutes per point; it is 10 per particle up to
N ~ 10^4, a small fraction of one per particle at 10^7: the gas there is the lattice start with
Maxwellian velocities, its event queue built, barely stirred, so that large-N points time the
early gas rather than the equilibrated fluid); the timed collisions of a point are
:data:`SCALING_SECONDS` times the rate of the point before it on its curve (the first point:
:data:`SCALING_FIRST_COLLISIONS`), so every point times a few seconds whatever the engine's
speed.  Written: DIR/scaling.csv (the columns :data:`SCALING_COLUMNS`, then the engine's event
counters per collision, ``<counter>_per_collision``, cell crossings among them, then the details
of the point: ``ns_per_event`` (per collision or cell crossing), ``rss_bytes_per_particle``, the peak resident memory the case added to its process
per particle, repeats, timed seconds, the rate of each run, equilibration collisions, start
seconds, cells per side, all-pairs), DIR/scaling.md (the table printed on stdout) and
DIR/scaling.png: ns per collision (1e9 / the median rate of the timed pieces) against N, log
axes, one line per (dimension, volume fraction), with vertical markers where the engine state
(N times the curve's state bytes per particle) fills this machine's L2 and L3 caches
(:func:`cache_sizes`, from /sys/devices/system/cpu/cpu0/cache); below it, the state bytes per
particle and the resident memory added per particle.  The progress (one line a point) goes to
stderr, the wall time of the whole to stdout.  Caveat: the lattice start numbers the particles
in the order of their sites, and a short run keeps them nearly so, so that particles near in
space are near in memory; at large N a run long enough to mix them would miss the caches more.
"""
from __future__ import annotations

import json
import math
import multiprocessing as mp
import resource
import statistics
import sys
import time

from .core.scene import scene_from_dict
from .engines import engine_class
from .errors import UsageError
from .runner import sample_row

DEFAULT_CASES = [
    # (engine, dimension, particles, volume_fraction, restitution, tangential_restitution,
    #  collisions, contact_time, observables[, friction]); a case with friction (Coulomb, mu)
    #  right after the same case without it shows what the effect costs
    ("fast", 3, 10976, 0.10, 1.0, -1.0, 2_000_000, 0.0, ()),
    ("fast", 3, 10976, 0.25, 1.0, -1.0, 2_000_000, 0.0, ()),
    ("fast", 3, 97556, 0.10, 1.0, -1.0, 4_000_000, 0.0, ()),
    ("fast", 3, 97556, 0.25, 1.0, -1.0, 4_000_000, 0.0, ()),
    ("fast", 3, 10976, 0.25, 0.9, 0.0, 2_000_000, 0.0, ()),
    ("fast", 3, 10976, 0.25, 0.9, 0.0, 2_000_000, 0.0, (), 0.3),
    ("fast", 3, 10976, 0.25, 0.9, 0.0, 2_000_000, 1e-4, ()),
    ("fast", 3, 10976, 0.25, 1.0, -1.0, 2_000_000, 0.0, ("kurtosis",)),
    ("fast", 2, 10_000, 0.25, 1.0, -1.0, 2_000_000, 0.0, ()),
    ("fast", 2, 100_000, 0.25, 1.0, -1.0, 4_000_000, 0.0, ()),
    ("reference", 3, 500, 0.25, 1.0, -1.0, 20_000, 0.0, ()),
]
#: `roughgas bench --engine dsmc`: DSMC, 3D rough (r = 0.9, beta = 0) at N = 10^5, 10^6, 10^7, and
#: the fast event-driven engine on the same gas at N ~ 10^5 for the cost per collision in one run
DSMC_CASES = [
    ("dsmc", 3, 100_000, 0.25, 0.9, 0.0, 20_000_000, 0.0, ()),
    ("dsmc", 3, 100_000, 0.25, 0.9, 0.0, 20_000_000, 0.0, (), 0.3),
    ("dsmc", 3, 1_000_000, 0.25, 0.9, 0.0, 20_000_000, 0.0, ()),
    ("dsmc", 3, 10_000_000, 0.25, 0.9, 0.0, 20_000_000, 0.0, ()),
    ("fast", 3, 97556, 0.25, 0.9, 0.0, 4_000_000, 0.0, ()),
]
#: the timed collisions of a fast case are run in this many pieces
CHUNKS = 10
#: the keys of every JSON line (the contract); under --json a line has these, plus
#: contact_time and observables where the case uses them
JSON_KEYS = ("dimension", "particles", "volume_fraction", "restitution", "tangential_restitution",
             "collisions", "seconds", "collisions_per_second", "peak_rss_bytes", "compile_seconds")


def _seconds_per_sample(e, sc, repeat=21):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sample_row(e, sc, e.time, 1.0)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


#: the position of friction (None: the paper's model) in a full case tuple
FRICTION = 9


def full_case(case) -> tuple:
    """A case tuple with every entry: friction (None, the paper's model) may be left out."""
    return tuple(case) + (None,) * (10 - len(case))


def case_scene(engine, dim, N, rho, r, beta, collisions, tc, observables, friction=None,
               equilibration=10.0):
    """The scene of a case, from the whole case tuple (engine and collisions are not part of
    it); a SceneError names what is wrong with it.  ``equilibration``: collisions per particle
    before the quench (not timed; 10 in every case but the large ones of ``--scaling``)."""
    extra = {} if friction is None else {"friction": friction}
    return scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
                                tangential_restitution=beta, equilibration=equilibration,
                                contact_time=tc,
                                observables=list(observables), **extra,
                                stop={"temperature": 1e-300, "collisions_per_particle": 1e300}))


def _case(engine, dim, N, rho, r, beta, collisions, tc, observables, friction, queue,
          equilibration=10.0, samples=True):
    sc = case_scene(engine, dim, N, rho, r, beta, collisions, tc, observables, friction,
                    equilibration)
    base_rss = _rss_bytes()
    s0 = time.perf_counter()
    e = engine_class(engine)(sc)
    e.start()
    start_s = time.perf_counter() - s0
    compile_s = e.compile_seconds
    # in CHUNKS pieces (which changes no event): the median rate of a piece is less exposed
    # to interference than the rate of the whole
    chunk_rates, seconds = [], 0.0
    pieces = CHUNKS if engine == "fast" else 1
    for k in range(1, pieces + 1):
        n0 = e.collisions
        t0 = time.perf_counter()
        e.advance(math.inf, collisions * k // pieces)
        dt = time.perf_counter() - t0
        seconds += dt
        if e.collisions > n0 and engine == "fast":
            chunk_rates.append((e.collisions - n0) / dt)
    done = e.collisions
    counters = e.counters()
    state_bytes = e.state_nbytes()
    per_sample = _seconds_per_sample(e, sc) if samples else math.nan
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    out = dict(engine=engine, dimension=dim, particles=N, volume_fraction=rho, restitution=r,
               tangential_restitution=beta, collisions=done, seconds=seconds,
               collisions_per_second=done / seconds, peak_rss_bytes=peak,
               state_bytes_per_particle=state_bytes / N, compile_seconds=compile_s,
               seconds_per_sample=per_sample, chunk_rates=chunk_rates, counters=counters)
    if not samples:  # --scaling: what it needs besides
        out["start_seconds"] = start_s
        out["base_rss_bytes"] = base_rss
        out["variant"] = e.variant()
    if tc > 0.0:
        out["contact_time"] = tc
    if observables:
        out["observables"] = list(observables)
    if friction is not None:
        out["friction"] = friction
    queue.put(out)


def _rss_bytes() -> int:
    """The resident memory of this process now (Linux /proc/self/statm; -1 elsewhere)."""
    try:
        import os
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return -1


def run_case(*args, **options) -> dict:
    """One case in a fresh process; a RuntimeError if that process ends without a result.
    ``options``: equilibration (collisions per particle, default 10) and samples (False: no
    timing of the samples, and the start seconds and the engine's variant in the result)."""
    import queue as _queue
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_case, args=(*args, q), kwargs=options)
    p.start()
    while True:
        try:
            out = q.get(timeout=1.0)
            break
        except _queue.Empty:
            if not p.is_alive():
                raise RuntimeError(f"bench case {args[:7]} failed (its process exited with "
                                   f"code {p.exitcode}; see its error above)") from None
    p.join()
    return out


def main(args) -> int:
    if getattr(args, "scaling", False):
        return scaling_main(args)
    # the options first, each in one line (a 0 must not fall back to a default)
    if args.collisions is not None and args.collisions < 1:
        raise UsageError(f"--collisions must be at least 1, not {args.collisions}")
    if args.particles is not None and args.particles < 2:
        raise UsageError(f"--particles must be at least 2, not {args.particles}")
    if args.dim is not None or args.particles is not None:
        cases = [(args.engine, args.dim or 3, args.particles or 10976, args.volume_fraction,
                  args.restitution, args.tangential_restitution,
                  1_000_000 if args.collisions is None else args.collisions,
                  args.contact_time, tuple(args.observables), args.friction)]
    else:
        cases = DSMC_CASES if args.engine == "dsmc" else DEFAULT_CASES
    cases = [full_case(c) for c in cases]
    if args.repeat < 1:
        raise UsageError(f"--repeat must be at least 1, not {args.repeat}")
    from .memory import check
    for case in cases:
        # a wrong option, or a case larger than the memory available, fails here, in one
        # line, before any process starts
        check(case_scene(*case), case[0], what=f"the case N = {case[2]}")
    done = []
    for case in cases:
        runs = [run_case(*case) for _ in range(args.repeat)]
        best = dict(runs[0])
        rates = [r["collisions_per_second"] for r in runs]
        chunks = [c for r in runs for c in r.pop("chunk_rates")]
        best.pop("chunk_rates", None)
        if chunks:
            best["collisions_per_second_chunk_median"] = statistics.median(chunks)
        if args.repeat > 1:
            best["seconds"] = statistics.median(r["seconds"] for r in runs)
            best["collisions_per_second"] = best["collisions"] / best["seconds"]
            best["repeats"] = args.repeat
            best["collisions_per_second_runs"] = rates
        if args.json:
            best = {k: v for k, v in best.items()
                    if k in JSON_KEYS or k in ("contact_time", "observables", "friction")}
        print(json.dumps(best), flush=True)
        if not args.json:
            spread = f" (runs {min(rates):.3g} to {max(rates):.3g})" if len(rates) > 1 else ""
            if chunks:
                spread += f", median of {len(chunks)} pieces {statistics.median(chunks):.3g}"
            extra = "".join([f" r={case[4]} beta={case[5]}" if (case[4], case[5]) != (1.0, -1.0) else "",
                             f" t_c={case[7]}" if case[7] > 0 else "",
                             f" observables={','.join(case[8])}" if case[8] else "",
                             f" friction={case[FRICTION]}" if case[FRICTION] is not None else ""])
            sample = (f", {1e3 * best['seconds_per_sample']:.3g} ms per sample"
                      if math.isfinite(best["seconds_per_sample"]) else "")
            print(f"# {case[0]} {case[1]}D N={case[2]} rho={case[3]}{extra}: "
                  f"{best['collisions_per_second']:.3g} collisions/s{spread}{sample}", file=sys.stderr)
        done.append((case, best))
    line = cost_comparison(done)
    if line and not args.json:
        print(line, file=sys.stderr)
    return 0


def cost_comparison(done) -> str | None:
    """The DSMC cases' cost per collision against the event-driven one of the same run (the
    fast engine on the same gas, ``DSMC_CASES``), as a line for stderr; None without both.
    ``done``: (case, result) pairs; a fast case's rate is its median piece where it has one."""
    def ns(best):
        rate = best.get("collisions_per_second_chunk_median", best["collisions_per_second"])
        return 1e9 / rate
    ed = [(c, b) for c, b in done if c[0] == "fast"]
    ds = [(c, b) for c, b in done if c[0] == "dsmc" and c[FRICTION] is None]
    if not ed or not ds:
        return None
    c_ed, b_ed = ed[0]
    parts = [f"N = {c[2]:,}: {ns(b):.0f} ns ({ns(b_ed) / ns(b):.0f} times cheaper)" for c, b in ds]
    return (f"# cost per collision, DSMC against the event-driven engine of this run (fast, "
            f"N = {c_ed[2]}, the same gas: {ns(b_ed):.0f} ns): " + "; ".join(parts))


# ---- --scaling: the cost per collision and the bytes per particle against N ----------------------

#: ``--scaling``: the particle numbers, and the (dimension, volume fraction) of each curve
SCALING_SIZES = (1_000, 10_000, 100_000, 1_000_000, 10_000_000)
SCALING_GRID = ((2, 0.01), (2, 0.25), (3, 0.01), (3, 0.25))
#: timed seconds aimed at per point: the collisions of a point are this times the rate of the
#: point before it on its curve (the first point of a curve times SCALING_FIRST_COLLISIONS)
SCALING_SECONDS = 2.5
SCALING_FIRST_COLLISIONS = 500_000
#: the equilibration of a point is 10 collisions per particle (as every bench case) but at most
#: this many seconds at the rate of the point before it: at N = 10^7 ten per particle would cost
#: minutes per point (3D, phi = 0.01: 5 10^6 collisions at 1.9 10^4 per second)
SCALING_EQUILIBRATION_SECONDS = 4.0
#: runs per point (the median is reported), by N: one run at 10^6 and 10^7
SCALING_REPEATS = {1_000: 2, 10_000: 2, 100_000: 2}
#: the columns of scaling.csv before the event counters (``<counter>_per_collision``) and the
#: details of the point
SCALING_COLUMNS = ("dimension", "volume_fraction", "particles", "collisions",
                   "collisions_per_second", "collisions_per_second_chunk_median",
                   "ns_per_collision", "state_bytes_per_particle", "peak_rss_bytes")


def cache_sizes() -> dict:
    """{level: bytes} of this machine's data (or unified) caches of cpu0, from
    /sys/devices/system/cpu/cpu0/cache/index*/ (else from sysconf); {} if neither knows."""
    import glob
    import os
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30}
    out = {}
    for d in sorted(glob.glob("/sys/devices/system/cpu/cpu0/cache/index*")):
        try:
            with open(f"{d}/type") as f:
                kind = f.read().strip()
            with open(f"{d}/level") as f:
                level = int(f.read())
            with open(f"{d}/size") as f:
                size = f.read().strip()
        except (OSError, ValueError):
            continue
        if kind == "Instruction" or not size:
            continue
        n = int(size[:-1]) * units[size[-1]] if size[-1] in units else int(size)
        out[level] = max(out.get(level, 0), n)
    if not out:
        for level in (1, 2, 3):
            name = "SC_LEVEL1_DCACHE_SIZE" if level == 1 else f"SC_LEVEL{level}_CACHE_SIZE"
            try:
                n = os.sysconf(name)
            except (ValueError, OSError):
                continue
            if n > 0:
                out[level] = n
    return out


def _round2(x: float) -> int:
    """x to two significant digits (a timed collision count that reads well in the table)."""
    if x < 100:
        return max(1, int(round(x)))
    e = 10 ** (int(math.floor(math.log10(x))) - 1)
    return int(round(x / e)) * e


def _run_here(*args, **options) -> dict:
    """A case in this process (the quick test of --scaling; its peak RSS is the process's)."""
    got = []

    class _Put:
        put = got.append
    _case(*args, _Put, **options)
    return got[0]


def scaling_point(dim: int, phi: float, N: int, collisions: int, repeats: int = 1,
                  equilibration_cap: float = math.inf, fresh: bool = True) -> dict:
    """One point of ``--scaling``: ``repeats`` fresh processes of the fast engine, elastic and
    smooth, each timing ``collisions`` collisions after an equilibration of
    min(10 N/2, equilibration_cap) collisions (at least 1); one row of scaling.csv.
    ``fresh=False``: in this process (a test's shortcut)."""
    eq = min(10.0, 2.0 * max(1.0, equilibration_cap) / N)
    case = full_case(("fast", dim, N, phi, 1.0, -1.0, collisions, 0.0, ()))
    case_scene(*case, equilibration=eq)  # a wrong point fails here, before any process starts
    runner = run_case if fresh else _run_here
    runs = [runner(*case, equilibration=eq, samples=False) for _ in range(repeats)]
    done = runs[0]["collisions"]
    seconds = statistics.median(r["seconds"] for r in runs)
    chunk = statistics.median(c for r in runs for c in r["chunk_rates"])
    counters = runs[0]["counters"]
    row = dict(dimension=dim, volume_fraction=phi, particles=N, collisions=done,
               collisions_per_second=done / seconds,
               collisions_per_second_chunk_median=chunk,
               ns_per_collision=1e9 / chunk,
               state_bytes_per_particle=runs[0]["state_bytes_per_particle"],
               peak_rss_bytes=max(r["peak_rss_bytes"] for r in runs))
    base = min(r["base_rss_bytes"] for r in runs)
    # the memory the case added to the process (python, numba and the kernels were there
    # before): the state, and whatever the start allocated on the way (lattice, cells, queue)
    row["rss_bytes_per_particle"] = ((row["peak_rss_bytes"] - base) / N if base > 0 else math.nan)
    for k, v in counters.items():
        if k not in ("collisions", "equilibration_collisions"):
            row[f"{k}_per_collision"] = v / done if done else math.nan
    # per event of the queue (a collision or a cell crossing): the cost of one pop, prediction
    # and update, which the number of crossings per collision (the density, and the gas still
    # stirring from its lattice at large N) does not move
    crossings = row.get("cell_crossings_per_collision", math.nan)
    row["ns_per_event"] = row["ns_per_collision"] / (1.0 + crossings)
    variant = runs[0]["variant"]
    row.update(repeats=repeats, seconds=seconds,
               collisions_per_second_runs=";".join(f"{r['collisions_per_second']:.4g}" for r in runs),
               equilibration_collisions=counters.get("equilibration_collisions", -1),
               start_seconds=statistics.median(r["start_seconds"] for r in runs),
               compile_seconds=runs[0]["compile_seconds"],
               cells_per_side=variant.get("cells_per_side", -1),
               all_pairs=bool(variant.get("all_pairs", False)))
    return row


def scaling(out_dir, grid=SCALING_GRID, sizes=SCALING_SIZES, seconds=SCALING_SECONDS,
            first_collisions=SCALING_FIRST_COLLISIONS, repeats=None,
            equilibration_seconds=SCALING_EQUILIBRATION_SECONDS, log=None, fresh=True) -> list:
    """The points of ``--scaling`` (each curve of ``grid`` over ``sizes``), written to
    out_dir/scaling.csv, out_dir/scaling.md and out_dir/scaling.png; returns the rows."""
    import pathlib
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    repeats = SCALING_REPEATS if repeats is None else repeats
    rows = []
    for dim, phi in grid:
        collisions, eq_cap = first_collisions, math.inf
        for N in sizes:
            t0 = time.perf_counter()
            row = scaling_point(dim, phi, N, collisions, repeats.get(N, 1), eq_cap, fresh)
            rows.append(row)
            if log is not None:
                log(f"# scaling {dim}D phi={phi} N={N}: {row['collisions']} collisions, "
                    f"{row['collisions_per_second_chunk_median']:.3g} collisions/s "
                    f"({row['ns_per_collision']:.0f} ns), {row['state_bytes_per_particle']:.0f} B "
                    f"per particle, {time.perf_counter() - t0:.1f} s wall")
            # the next N: about `seconds` of timing at this point's rate
            collisions = _round2(max(1000.0, seconds * row["collisions_per_second"]))
            eq_cap = equilibration_seconds * row["collisions_per_second"]
    write_scaling_csv(rows, out / "scaling.csv")
    (out / "scaling.md").write_text(scaling_table(rows))
    plot_scaling(rows, out / "scaling.png", cache_sizes())
    return rows


def write_scaling_csv(rows, path):
    import csv
    keys = list(SCALING_COLUMNS)
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def scaling_table(rows) -> str:
    """The markdown table of the scaling rows."""
    head = ("| D | phi | N | timed collisions | collisions/s | chunk median /s | ns/collision | "
            "ns/event | state B/particle | RSS added B/particle | peak RSS MB | crossings/collision | "
            "start s |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(f"| {r['dimension']} | {r['volume_fraction']} | {r['particles']} | "
                     f"{r['collisions']} | {r['collisions_per_second']:.4g} | "
                     f"{r['collisions_per_second_chunk_median']:.4g} | {r['ns_per_collision']:.0f} | "
                     f"{r['ns_per_event']:.0f} | "
                     f"{r['state_bytes_per_particle']:.1f} | {r['rss_bytes_per_particle']:.0f} | "
                     f"{r['peak_rss_bytes'] / 2**20:.0f} | "
                     f"{r.get('cell_crossings_per_collision', math.nan):.3g} | "
                     f"{r['start_seconds']:.1f} |")
    return "\n".join(lines) + "\n"


def plot_scaling(rows, path, caches):
    """Cost per collision (ns) against N (log x), one line per (dimension, volume fraction),
    with vertical markers where the engine state (N times the state bytes per particle of the
    curve's largest N) reaches the L2 and the L3 cache; below, the bytes per particle."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 8.5), sharex=True,
                                 gridspec_kw={"height_ratios": (3, 2)})
    curves = []
    for r in rows:
        if (r["dimension"], r["volume_fraction"]) not in curves:
            curves.append((r["dimension"], r["volume_fraction"]))
    for i, (dim, phi) in enumerate(curves):
        pts = sorted((r for r in rows if (r["dimension"], r["volume_fraction"]) == (dim, phi)),
                     key=lambda r: r["particles"])
        N = [r["particles"] for r in pts]
        color = f"C{i}"
        a1.plot(N, [r["ns_per_collision"] for r in pts], "o-", color=color,
                label=f"{dim}D, $\\phi$ = {phi}")
        a2.plot(N, [r["state_bytes_per_particle"] for r in pts], "o-", color=color,
                label=f"{dim}D, $\\phi$ = {phi}: engine state")
        a2.plot(N, [r["rss_bytes_per_particle"] for r in pts], "x:", color=color,
                alpha=0.6, label=f"{dim}D, $\\phi$ = {phi}: peak RSS added")
        bpp = pts[-1]["state_bytes_per_particle"]
        for level, ls in ((2, "--"), (3, "-.")):
            if level in caches and bpp > 0:
                for ax in (a1, a2):
                    ax.axvline(caches[level] / bpp, color=color, ls=ls, lw=0.9, alpha=0.7)
    for level, ls in ((2, "--"), (3, "-.")):
        if level in caches:
            a1.plot([], [], color="gray", ls=ls,
                    label=f"state = L{level} ({caches[level] / 2**20:g} MiB)")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_ylabel("ns per collision (median of the timed pieces)")
    a1.set_title("roughgas fast engine, elastic smooth: cost per collision against N")
    a1.legend(fontsize=8)
    a1.grid(True, which="both", alpha=0.3)
    a2.set_yscale("log")
    a2.set_xlabel("particles N")
    a2.set_ylabel("bytes per particle")
    a2.legend(fontsize=7, ncol=2)
    a2.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def scaling_main(args) -> int:
    """``roughgas bench --scaling [--dim D] [--scaling-out DIR]``: the grid (one dimension
    with --dim), its table on stdout and DIR/scaling.{csv,md,png}."""
    if args.particles is not None or args.collisions is not None:
        raise UsageError("--scaling chooses its particle numbers and collisions itself: "
                         "leave out --particles and --collisions")
    if args.engine != "fast":
        raise UsageError(f"--scaling measures the fast engine, not {args.engine}")
    grid = [g for g in SCALING_GRID if args.dim is None or g[0] == args.dim]
    t0 = time.perf_counter()
    rows = scaling(args.scaling_out, grid=grid, log=lambda m: print(m, file=sys.stderr, flush=True))
    print(scaling_table(rows), end="")
    caches = ", ".join(f"L{k} {v / 2**20:g} MiB" for k, v in sorted(cache_sizes().items()))
    print(f"\n# {len(rows)} points in {time.perf_counter() - t0:.0f} s wall; caches: {caches}; "
          f"{args.scaling_out}/scaling.csv, scaling.md, scaling.png", flush=True)
    return 0
