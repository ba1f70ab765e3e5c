"""The report's kept runs follow the rule of every other command: a run of another scene is
refused in one line, and rerun with --force."""
import json

import pytest

from roughgas.core.scene import scene_from_dict
from roughgas.ensemble import StaleResult, run_task
from roughgas.verification.report.runs import run_distribution_task


def _scene(r):
    return scene_from_dict(dict(dimension=2, particles=60, volume_fraction=0.05, restitution=r,
                                tangential_restitution=0.0, stop={"temperature": 0.5}))


def test_a_stale_kept_run_is_refused_and_rerun_with_force(tmp_path):
    out = tmp_path / "runs" / "x"
    run_task(_scene(0.9).to_dict(), str(out), "dsmc")
    asked = _scene(0.5).to_dict()
    with pytest.raises(StaleResult, match="restitution"):
        run_distribution_task(asked, str(out), "dsmc")
    run_distribution_task(asked, str(out), "dsmc", force=True)
    meta = json.loads((out / "run.json").read_text())
    assert meta["scene"]["restitution"] == 0.5 and (out / "distributions.csv").exists()
