"""Where the fast engine's time goes: a `perf` profile by compiled kernel function.

    python benchmarks/profile.py [--dim 3 --particles 10976 --volume-fraction 0.25
                                  --collisions 2000000]

numba's machine code carries no symbols that perf can see.  This script compiles the kernels
afresh (a private cache folder), writes /tmp/perf-<pid>.map with the address of every function
of the event loop's module, runs the case under ``perf record`` and prints each function's
share of the samples taken in compiled code.  Functions inlined by the compiler (the collision
rule, the contact time, the cell crossing) count in their caller.  Needs Linux ``perf``.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(a):
    sys.path.insert(0, str(ROOT))
    from roughgas.core.scene import scene_from_dict
    from roughgas import fast

    sc = scene_from_dict(dict(dimension=a.dim, particles=a.particles,
                              volume_fraction=a.volume_fraction, restitution=a.restitution,
                              tangential_restitution=a.tangential_restitution, equilibration=10,
                              stop={"temperature": 1e-300, "collisions_per_particle": 1e300}))
    e = fast.FastEngine(sc)
    e.start()
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for disp in e.kern:
            for cres in disp.overloads.values():
                lib = cres.library
                obj = Path(tmp) / "k.o"
                obj.write_bytes(lib._get_compiled_object())
                nm = subprocess.run(["nm", "-S", str(obj)], capture_output=True, text=True).stdout
                for row in nm.splitlines():
                    f = row.split()
                    if len(f) == 4 and f[2] in "TtWw":
                        addr = lib._codegen._engine.get_function_address(f[3])
                        if addr:
                            m = re.search(r"(run_events|predict_all|predict|scan|collide_pair|"
                                          r"tree_update|tree_build|crossing|move_cell)", f[3])
                            name = m.group(1) if m else f[3][:40]
                            if "cpython" in f[3] or f[3].startswith("cfunc"):
                                name += " (wrapper)"
                            if name == "scan":  # two specialisations: full and slab
                                name += " (full)" if "Literal_5bint_5d_28_2d1" in f[3] else " (slab)"
                            lines.append(f"{addr:x} {int(f[1], 16):x} {name}")
    Path(f"/tmp/perf-{os.getpid()}.map").write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    e.advance(math.inf, a.collisions)
    s = time.perf_counter() - t0
    counters = e.counters()
    print(f"{a.collisions / s:.3e} collisions/s (under perf); per collision: " +
          ", ".join(f"{k} {v / max(1, counters['collisions']):.2f}" for k, v in counters.items()
                    if k != "collisions"))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dim", type=int, default=3)
    p.add_argument("--particles", type=int, default=10976)
    p.add_argument("--volume-fraction", type=float, default=0.25)
    p.add_argument("--restitution", type=float, default=1.0)
    p.add_argument("--tangential-restitution", type=float, default=-1.0)
    p.add_argument("--collisions", type=int, default=2_000_000)
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        return _child(a)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"), OPENBLAS_NUM_THREADS="1")
        cmd = ["perf", "record", "-q", "-o", str(data), sys.executable, __file__, "--child",
               *(argv if argv is not None else sys.argv[1:])]
        subprocess.run(cmd, env=env, check=True)
        rep = subprocess.run(["perf", "report", "-i", str(data), "--no-children", "--sort",
                              "symbol", "--stdio"], capture_output=True, text=True).stdout
    shares = {}
    known = ("run_events", "predict_all", "predict", "scan", "collide_pair", "tree_update",
             "tree_build", "crossing", "move_cell")
    for row in rep.splitlines():
        m = re.match(r"\s*([\d.]+)%\s+\[\.\]\s+(\S+(?: \((?:full|slab|wrapper)\))?)", row)
        if m and m.group(2).split(" ")[0] in known:
            shares[m.group(2)] = shares.get(m.group(2), 0.0) + float(m.group(1))
    total = sum(shares.values())
    print(f"share of the samples in compiled code ({total:.1f} % of all samples, the rest is "
          "start-up and compilation):")
    for name, sh in sorted(shares.items(), key=lambda kv: -kv[1]):
        print(f"  {100 * sh / total:5.1f} %  {name}")


if __name__ == "__main__":
    main()
