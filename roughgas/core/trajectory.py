"""The result of a run, the same type for every engine: samples plus metadata."""
from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .scene import Scene

__all__ = ["Trajectory", "BASE_COLUMNS", "write_atomic", "versions"]

#: the columns of energies.csv, in this order, followed by the observables the scene asks for
BASE_COLUMNS = ("t", "tau", "T", "R", "collisions_per_particle")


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


def write_atomic(path: Path, text: str):
    """Write text to path through a temporary file in the same folder and a rename.  The file
    gets the permissions a plain open() would give it (0666 less the umask), not the 0600 of
    the temporary file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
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
    and the run metadata (engine, seed, versions, effects used, event counts, wall time)."""
    samples: pd.DataFrame
    scene: Scene
    metadata: dict = field(default_factory=dict)

    def energies_csv(self) -> str:
        return self.samples.to_csv(index=False, float_format="%.17g")

    def write(self, out_dir: str | Path):
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "energies.csv", self.energies_csv())
        meta = {**self.metadata, "scene": self.scene.to_dict()}
        write_atomic(out / "run.json", json.dumps(meta, indent=2, sort_keys=True, default=str) + "\n")
