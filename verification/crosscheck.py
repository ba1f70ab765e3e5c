"""Reference against fast, event for event, from the same scene and seed: the same collisions
(the same pairs in the same order at the same times) and the same energies.csv.

The two engines perform the same floating-point operations in the same order, so they agree
bit for bit: :meth:`CrossCheck.passed` asks for exactly that by default (every time equal,
``max_time_rel == 0.0``, and byte-identical ``energies.csv``).  The relative differences are
still measured and reported, so that a failure says how far apart the engines are."""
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
    collisions_compared: int          # collisions logged by both engines (the shorter log)
    first_mismatch: int | None        # index of the first collision with other pairs, or of
                                      # the end of the shorter log; None if the logs agree
    max_time_rel: float               # largest relative difference of collision times
    max_energies_rel: float           # largest relative difference in energies.csv
    identical_energies_csv: bool      # energies.csv byte for byte
    fast_mismatch_event: tuple | None = None
    reference_mismatch_event: tuple | None = None
    fast_collisions: int = 0          # length of each engine's event log
    reference_collisions: int = 0
    time_mismatches: int = 0          # collisions (same pair) at a different time

    @property
    def same_pairs(self) -> bool:
        """Both logs have the same length and the same pairs in the same order."""
        return self.first_mismatch is None

    def passed(self, time_rtol: float = 0.0, energies_rtol: float = 0.0) -> bool:
        """Bit for bit by default: the same pairs, every time equal, identical energies.csv.
        Tolerances > 0 relax the times and the samples (for diagnostics only)."""
        exact_csv = self.identical_energies_csv or energies_rtol > 0.0
        return (self.same_pairs and self.max_time_rel <= time_rtol
                and self.max_energies_rel <= energies_rtol and exact_csv)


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
    first, max_rel, time_mismatches = None, 0.0, 0
    for k in range(n):
        (fi, fj, ft), (ri, rj, rt) = fl[k], rl[k]
        if (fi, fj) != (ri, rj):
            first = k
            break
        if ft != rt:
            time_mismatches += 1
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
                      reference_mismatch_event=rl[first] if first is not None and first < len(rl) else None,
                      fast_collisions=len(fl), reference_collisions=len(rl),
                      time_mismatches=time_mismatches)
