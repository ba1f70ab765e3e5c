"""`roughgas bench`: collisions per second of the engines on fixed work.

Each case runs in a fresh process (so that its peak resident memory is its own): the scene's
equilibrated fluid is prepared first (not timed), then a fixed number of collisions is timed.
One JSON line per case with the keys
``dimension, particles, volume_fraction, restitution, tangential_restitution, collisions,
seconds, collisions_per_second, peak_rss_bytes, compile_seconds`` (plus ``engine``,
``state_bytes_per_particle``, the bytes of every array of the engine's state, event queue included,
per particle, and the engine's event counters).  Timings are noisy: compare ratios
measured in one run, and repeat (``--repeat``) to get a median.
"""
from __future__ import annotations

import json
import math
import multiprocessing as mp
import resource
import statistics
import sys
import time

DEFAULT_CASES = [
    # (engine, dimension, particles, volume_fraction, restitution, tangential_restitution, collisions)
    ("fast", 3, 10976, 0.10, 1.0, -1.0, 2_000_000),
    ("fast", 3, 10976, 0.25, 1.0, -1.0, 2_000_000),
    ("fast", 3, 97556, 0.25, 1.0, -1.0, 4_000_000),
    ("fast", 3, 10976, 0.25, 0.9, 0.0, 2_000_000),
    ("fast", 2, 10_000, 0.25, 1.0, -1.0, 2_000_000),
    ("fast", 2, 100_000, 0.25, 1.0, -1.0, 4_000_000),
    ("reference", 3, 500, 0.25, 1.0, -1.0, 20_000),
]


def _case(engine, dim, N, rho, r, beta, collisions, queue):
    from roughgas.scene import scene_from_dict
    sc = scene_from_dict(dict(dimension=dim, particles=N, volume_fraction=rho, restitution=r,
                              tangential_restitution=beta, equilibration=10,
                              stop={"temperature": 1e-300, "collisions_per_particle": 1e300}))
    if engine == "fast":
        import fast
        e = fast.FastEngine(sc)
        e.tau_per_t = 1.0
        e.start()
        compile_s = e.compile_seconds
        t0 = time.perf_counter()
        e._advance(math.inf, collisions, e.coef, sc.contact_time)
        seconds = time.perf_counter() - t0
        done = int(e.ncoll[0])
        counters = dict(zip(fast.engine.COUNTER_NAMES, (int(c) for c in e.cnt)))
        state_bytes = e.state_nbytes()
    else:
        import reference
        e = reference.ReferenceEngine(sc)
        e.start()
        compile_s = 0.0
        t0 = time.perf_counter()
        done = 0
        while done < collisions:
            done += e.step()
        seconds = time.perf_counter() - t0
        counters = dict(e.counters)
        state_bytes = math.nan
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    queue.put(dict(engine=engine, dimension=dim, particles=N, volume_fraction=rho, restitution=r,
                   tangential_restitution=beta, collisions=done, seconds=seconds,
                   collisions_per_second=done / seconds, peak_rss_bytes=peak,
                   state_bytes_per_particle=state_bytes / N, compile_seconds=compile_s,
                   counters=counters))


def run_case(*args) -> dict:
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_case, args=(*args, q))
    p.start()
    out = q.get()
    p.join()
    return out


def main(args) -> int:
    if args.dim is not None or args.particles is not None:
        cases = [(args.engine, args.dim or 3, args.particles or 10976, args.volume_fraction,
                  args.restitution, args.tangential_restitution, args.collisions or 1_000_000)]
    else:
        cases = DEFAULT_CASES
    for case in cases:
        runs = [run_case(*case) for _ in range(args.repeat)]
        best = dict(runs[0])
        rates = [r["collisions_per_second"] for r in runs]
        if args.repeat > 1:
            best["seconds"] = statistics.median(r["seconds"] for r in runs)
            best["collisions_per_second"] = best["collisions"] / best["seconds"]
            best["repeats"] = args.repeat
            best["collisions_per_second_runs"] = rates
        if args.json:
            for k in ("counters", "state_bytes_per_particle", "engine", "collisions_per_second_runs"):
                best.pop(k, None)
        print(json.dumps(best), flush=True)
        if not args.json:
            spread = f" (runs {min(rates):.3g} to {max(rates):.3g})" if len(rates) > 1 else ""
            print(f"# {case[0]} {case[1]}D N={case[2]} rho={case[3]}: "
                  f"{best['collisions_per_second']:.3g} collisions/s{spread}", file=sys.stderr)
    return 0
