"""Long statistical validations (marker `validation`; run with `pytest -m validation`).

The engines agree bit for bit on the same seed, so comparing them on the same seeds would
prove nothing statistical: here each engine runs its own, disjoint set of seeds, and the
ensemble means of T and R must agree within their combined standard errors."""
import numpy as np
import pytest

from roughgas.runner import run
from roughgas.core.scene import load_scene
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.validation


def ensemble(engine, scene, seeds):
    frames = [run(scene.replace(seed=s), engine=engine).samples for s in seeds]
    n = min(len(f) for f in frames)
    T = np.array([f["T"].to_numpy()[:n] for f in frames])
    R = np.array([f["R"].to_numpy()[:n] for f in frames])
    return T, R


@pytest.mark.parametrize("name,overrides", [
    ("2d_small", {"tangential_restitution": 0.0, "stop": {"temperature": 0.05}}),
    ("3d_medium", {"tangential_restitution": 0.0, "stop": {"temperature": 0.2}}),
])
def test_engines_agree_statistically(name, overrides):
    sc = load_scene(ROOT / "scenes" / f"{name}.toml")
    sc = sc.replace(**{k: ({**sc.to_dict()[k], **v} if isinstance(v, dict) else v)
                       for k, v in overrides.items()})
    Tr, Rr = ensemble("reference", sc, range(1, 9))
    Tf, Rf = ensemble("fast", sc, range(101, 109))
    n = min(Tr.shape[1], Tf.shape[1])
    for a, b in ((Tr[:, 1:n], Tf[:, 1:n]), (Rr[:, 2:n], Rf[:, 2:n])):
        se = np.sqrt(a.var(axis=0, ddof=1) / len(a) + b.var(axis=0, ddof=1) / len(b))
        z = np.abs(a.mean(axis=0) - b.mean(axis=0)) / se
        # the sample times are correlated; allow the largest |z| of ~n draws, bound 4
        assert np.max(z) < 4.0, z
