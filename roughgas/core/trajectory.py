"""The result of a run, the same type for every engine: samples plus metadata, and the velocity
and spin distributions at a few samples where the run was asked for them (``distributions.csv``,
:data:`DISTRIBUTION_COLUMNS`)."""
from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .observables import BIN_WIDTH
from .scene import Scene

__all__ = ["Trajectory", "BASE_COLUMNS", "DISTRIBUTION_COLUMNS", "distributions_frame",
           "write_atomic", "versions"]

#: the columns of energies.csv, in this order, followed by the observables the scene asks for
BASE_COLUMNS = ("t", "tau", "T", "R", "collisions_per_particle")
#: the columns of distributions.csv: quantity "v" (speed |v - V|) or "omega" (spin magnitude);
#: x the bin centre in thermal units (v / sqrt(2 T_tr), omega / sqrt(2 T_rot / I)); density with
#: sum(density) * bin width = 1 (see :func:`roughgas.core.observables.distribution`)
DISTRIBUTION_COLUMNS = ("t", "tau", "quantity", "x", "density")


def distributions_frame(entries: list[dict], samples: pd.DataFrame, particles: int) -> pd.DataFrame:
    """distributions.csv as a DataFrame from the runner's entries ``{"sample": k, "quantity":
    q, "counts": [...]}`` (histograms of :func:`~.observables.distribution`, bins of width
    BIN_WIDTH from 0): t and tau of sample k, every bin's centre and count / (N BIN_WIDTH)."""
    parts = []
    for e in entries:
        counts = np.asarray(e["counts"], dtype=np.int64)
        j = np.arange(len(counts))
        row = samples.iloc[int(e["sample"])]
        parts.append(pd.DataFrame({
            "t": np.full(len(j), float(row["t"])), "tau": np.full(len(j), float(row["tau"])),
            "quantity": e["quantity"], "x": (j + 0.5) * BIN_WIDTH,
            "density": counts / (particles * BIN_WIDTH)}))
    if not parts:
        return pd.DataFrame({c: [] for c in DISTRIBUTION_COLUMNS})
    return pd.concat(parts, ignore_index=True)[list(DISTRIBUTION_COLUMNS)]


def versions() -> dict:
    """The versions a run's metadata records."""
    import platform

    import numba
    import numpy

    from .._version import __version__
    return {"roughgas_version": __version__, "numpy_version": numpy.__version__,
            "numba_version": numba.__version__, "python_version": platform.python_version()}


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: Path, text: str | bytes):
    """Write text (UTF-8) or bytes to path through a temporary file in the same folder and a
    rename.  The file gets the permissions a plain open() would give it (0666 less the umask),
    not the 0600 of the temporary file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            f.write(text if isinstance(text, bytes) else text.encode("utf-8"))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@dataclass
class Trajectory:
    """Samples at the scene's times (a DataFrame with BASE_COLUMNS + observables), the scene,
    and the run metadata (engine, seed, versions, effects used, event counts, wall time);
    ``distributions`` (a DataFrame of DISTRIBUTION_COLUMNS) only where the run was asked for
    them, else None and no distributions.csv."""
    samples: pd.DataFrame
    scene: Scene
    metadata: dict = field(default_factory=dict)
    distributions: pd.DataFrame | None = None

    def energies_csv(self) -> str:
        return self.samples.to_csv(index=False, float_format="%.17g")

    def distributions_csv(self) -> str:
        return self.distributions.to_csv(index=False, float_format="%.17g")

    def write(self, out_dir: str | Path):
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "energies.csv", self.energies_csv())
        if self.distributions is not None:
            write_atomic(out / "distributions.csv", self.distributions_csv())
        # run.json keeps every field with the value the physics used (inertia included, as
        # before derived defaults were left out of scene.toml): its readers rely on it
        meta = {**self.metadata, "scene": self.scene.to_dict(resolved=True)}
        write_atomic(out / "run.json", json.dumps(strict_json(meta), indent=2, sort_keys=True, default=str,
                                                  allow_nan=False) + "\n")


#: how run.json spells the floats that strict JSON has no literal for (friction = inf, a NaN)
NONFINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def strict_json(obj):
    """obj with every non-finite float replaced by its name in :data:`NONFINITE`, so that
    run.json is JSON that every reader accepts (Python's json writes Infinity, which is not)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, dict):
        return {k: strict_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v) for v in obj]
    return obj


def from_strict_json(obj):
    """The inverse of :func:`strict_json` (for the scene of a run.json)."""
    if isinstance(obj, str) and obj in NONFINITE:
        return NONFINITE[obj]
    if isinstance(obj, dict):
        return {k: from_strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [from_strict_json(v) for v in obj]
    return obj
