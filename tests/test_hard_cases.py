"""Every case of the hard-case catalogue passes in its small version."""
import pytest

from roughgas.cli import main
from roughgas.verification.hard_cases import CASES, run_catalogue


@pytest.mark.parametrize("name", list(CASES))
def test_hard_case(name):
    row = run_catalogue(False, [name]).iloc[0]
    assert row["passed"], f"{name}: measured {row['measured']} (tolerance {row['tolerance']}): {row['note']}"


def test_collapse_is_a_clear_error_with_nonzero_exit(tmp_path, capsys):
    rc = main(["run", "--out", str(tmp_path / "c"), "--quiet", "--set", "particles=400",
               "--set", "volume_fraction=0.5", "--set", "restitution=0.2",
               "--set", "tangential_restitution=-1", "--set", "stop.temperature=1e-6"])
    err = capsys.readouterr().err
    assert rc == 3 and "inelastic collapse" in err and "particles" in err
    # the samples taken before the collapse are kept, and run.json says how the run ended
    import json
    import pandas as pd
    df = pd.read_csv(tmp_path / "c" / "energies.csv")
    assert len(df) >= 1 and df["t"].iloc[0] == 0.0
    meta = json.loads((tmp_path / "c" / "run.json").read_text())
    assert meta["stopped_by"] == "inelastic_collapse" and "particles" in meta["collapse"]


def test_hard_cases_command_prints_the_table(capsys):
    assert main(["hard-cases", "--case", "invalid_states", "--case", "start_at_contact"]) == 0
    out = capsys.readouterr().out
    assert "case" in out and "measured" in out and "invalid_states" in out and "True" in out
