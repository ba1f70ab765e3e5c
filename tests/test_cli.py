"""The command line: outputs, errors (one line, exit code 2), the theory CSV."""
import csv
import io
import json
import subprocess
import sys

import pandas as pd
import pytest

from roughgas.cli import main


def run_cli(args, capsys):
    rc = main(args)
    out, err = capsys.readouterr()
    return rc, out, err


def test_run_writes_energies_and_metadata(tmp_path, capsys):
    out = tmp_path / "o"
    rc, stdout, err = run_cli(["run", "--engine", "reference", "--out", str(out), "--quiet",
                               "--set", "particles=50", "--set", "stop.temperature=0.5"], capsys)
    assert rc == 0 and stdout == "" and err == ""
    df = pd.read_csv(out / "energies.csv")
    assert list(df.columns) == ["t", "tau", "T", "R", "collisions_per_particle"]
    meta = json.loads((out / "run.json").read_text())
    assert meta["engine"] == "reference" and meta["scene"]["particles"] == 50
    assert meta["effects"]["rotation"] is True


def test_existing_output_is_refused_without_force(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("earlier work")
    rc, _, err = run_cli(["run", "--engine", "reference", "--out", str(out), "--set", "particles=20"], capsys)
    assert rc == 2 and "exists" in err and len(err.strip().splitlines()) == 1
    assert (out / "keep.txt").read_text() == "earlier work"


@pytest.mark.parametrize("args,needle", [
    (["run", "/no/such/scene.toml"], "not found"),
    (["run", "--engine", "reference", "--set", "restitution=2"], "restitution"),
    (["run", "--engine", "reference", "--set", "colour=3"], "colour"),
])
def test_bad_input_is_one_line_with_exit_code_2(args, needle, capsys, tmp_path):
    rc, _, err = run_cli(args + ["--out", str(tmp_path / "x")], capsys)
    assert rc == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x" / "energies.csv").exists()


def test_theory_prints_csv(capsys):
    rc, out, _ = run_cli(["theory", "--dim", "2", "--r", "0.99", "--beta", "0", "--tau-max", "1e4",
                          "--points", "5"], capsys)
    assert rc == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["tau", "T", "R"] and len(rows) == 6
    assert float(rows[-1][0]) == pytest.approx(1e4)


def test_console_script_entry_point():
    p = subprocess.run([sys.executable, "-m", "roughgas", "theory", "--dim", "3", "--r", "0.6",
                        "--beta", "-0.9", "--tau-max", "10", "--points", "2", "--solver", "exact"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("tau,T,R")
