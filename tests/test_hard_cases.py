"""Every case of the hard-case catalogue passes in its small version, each of its named checks
with its own tolerance and the source of that tolerance."""
import json

import pandas as pd
import pytest

from roughgas.cli import main
from roughgas.verification.hard_cases import CASES, checks_table, run_catalogue


@pytest.mark.parametrize("name", list(CASES))
def test_hard_case(name):
    df = run_catalogue(False, [name])
    row = df.iloc[0]
    checks = checks_table(df)
    assert len(checks) >= 1 and (checks["tolerance_source"].str.len() > 10).all()
    # the headline columns are the first check's, and the case passes iff every check does
    assert (row["measured"], row["tolerance"]) == (checks["measured"].iloc[0], checks["tolerance"].iloc[0]) \
        or row["failed"] == "crashed"
    assert row["passed"] == bool(checks["passed"].all())
    failed = checks[~checks["passed"]]
    assert row["passed"], f"{name}: {row['note']}\n" + "\n".join(
        f"  {c.check}: measured {c.measured!r} {c.relation} {c.tolerance!r} fails ({c.tolerance_source})"
        for c in failed.itertuples())


def test_collapse_is_a_clear_error_with_nonzero_exit(tmp_path, capsys):
    rc = main(["run", "--out", str(tmp_path / "c"), "--quiet", "--set", "particles=400",
               "--set", "volume_fraction=0.5", "--set", "restitution=0.2",
               "--set", "tangential_restitution=-1", "--set", "stop.temperature=1e-6"])
    err = capsys.readouterr().err
    assert rc == 3 and "inelastic collapse" in err and "particles" in err
    # the samples taken before the collapse are kept, and run.json says how the run ended
    df = pd.read_csv(tmp_path / "c" / "energies.csv")
    assert len(df) >= 1 and df["t"].iloc[0] == 0.0
    meta = json.loads((tmp_path / "c" / "run.json").read_text())
    assert meta["stopped_by"] == "inelastic_collapse" and "particles" in meta["collapse"]


def test_hard_cases_command_prints_the_table(capsys):
    assert main(["hard-cases", "--case", "invalid_states", "--case", "start_at_contact"]) == 0
    out = capsys.readouterr().out
    assert "case" in out and "measured" in out and "invalid_states" in out and "True" in out
