"""Reference against fast, event for event: the same collisions (pairs in the same order, times
to a relative tolerance) and the same energies.csv, from the same scene and seed."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.scene import Scene
from ..fast import FastEngine
from ..reference import ReferenceEngine
from ..runner import Runner


@dataclass
class CrossCheck:
    collisions_compared: int
    first_mismatch: int | None        # index of the first differing collision, or None
    max_time_rel: float               # largest relative difference of collision times
    max_energies_rel: float           # largest relative difference in energies.csv
    identical_energies_csv: bool
    fast_mismatch_event: tuple | None = None
    reference_mismatch_event: tuple | None = None

    def passed(self, time_rtol=1e-10, energies_rtol=1e-9) -> bool:
        return (self.first_mismatch is None and self.max_time_rel <= time_rtol
                and self.max_energies_rel <= energies_rtol)


def compare_engines(scene: Scene, collisions: int) -> CrossCheck:
    """Run both engines for the first `collisions` collisions after the quench and compare."""
    sc = scene.replace(stop={**scene.to_dict()["stop"],
                             "collisions_per_particle": 2.0 * collisions / scene.particles})
    ref = ReferenceEngine(sc, log_capacity=collisions)
    tr_ref = Runner(sc, engine=ref).run()
    fe = FastEngine(sc, log_capacity=collisions)
    tr_fast = Runner(sc, engine=fe).run()
    fl = fe.event_log()
    rl = ref.event_log()
    n = min(len(fl), len(rl))
    first, max_rel = None, 0.0
    for k in range(n):
        (fi, fj, ft), (ri, rj, rt) = fl[k], rl[k]
        if (fi, fj) != (ri, rj):
            first = k
            break
        rel = abs(ft - rt) / abs(rt) if rt != 0 else abs(ft)
        max_rel = max(max_rel, rel)
    if first is None and len(fl) != len(rl):
        first = n
    a = tr_ref.samples.to_numpy(float)
    b = tr_fast.samples.to_numpy(float)
    if a.shape != b.shape:
        e_rel = math.inf
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(a != 0, np.abs(a - b) / np.abs(a), np.abs(b))
        e_rel = float(np.max(d)) if d.size else 0.0
    return CrossCheck(collisions_compared=n, first_mismatch=first, max_time_rel=max_rel,
                      max_energies_rel=e_rel,
                      identical_energies_csv=tr_ref.energies_csv() == tr_fast.energies_csv(),
                      fast_mismatch_event=fl[first] if first is not None and first < len(fl) else None,
                      reference_mismatch_event=rl[first] if first is not None and first < len(rl) else None)

