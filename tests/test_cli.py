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


def test_bench_prints_one_json_line_per_case_with_the_contract_keys():
    from roughgas.bench import JSON_KEYS
    base = [sys.executable, "-m", "roughgas", "bench", "--dim", "2", "--particles", "300",
            "--collisions", "3000", "--json"]
    p = subprocess.run(base, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 1 and p.stderr == ""
    row = json.loads(lines[0])
    assert tuple(row) == JSON_KEYS
    assert row["collisions"] == 3000 and row["collisions_per_second"] > 0
    assert row["seconds"] > 0 and row["peak_rss_bytes"] > 0
    # an effect a case asks for is named in its line
    p = subprocess.run(base + ["--contact-time", "1e-4", "--observables", "kurtosis",
                               "--restitution", "0.9", "--tangential-restitution", "0"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    row = json.loads(p.stdout)
    assert row["contact_time"] == 1e-4 and row["observables"] == ["kurtosis"]
    assert set(row) == set(JSON_KEYS) | {"contact_time", "observables"}


def test_the_dsmc_bench_compares_its_cost_per_collision_with_the_event_driven_engines():
    """`roughgas bench --engine dsmc` ends with the cost per collision of each DSMC case (without
    friction) against the fast engine's on the same gas in the same run (its median piece)."""
    from roughgas.bench import DSMC_CASES, cost_comparison, full_case
    cases = [full_case(c) for c in DSMC_CASES]
    assert sum(c[0] == "fast" for c in cases) == 1
    rates = {100_000: 5e6, 1_000_000: 4e6, 10_000_000: 2.5e6, 97556: 2e5}
    done = [(c, {"collisions_per_second": rates[c[2]] / (2 if c[0] == "fast" else 1),
                 **({"collisions_per_second_chunk_median": rates[c[2]]} if c[0] == "fast" else {})})
            for c in cases]
    line = cost_comparison(done)
    assert line.startswith("# cost per collision") and "5000 ns" in line
    assert "N = 100,000: 200 ns (25 times cheaper)" in line
    assert "N = 1,000,000: 250 ns (20 times cheaper)" in line and "N = 10,000,000: 400 ns (12 times" in line
    assert cost_comparison([d for d in done if d[0][0] == "dsmc"]) is None


def test_bench_refuses_a_wrong_option_in_one_line():
    p = subprocess.run([sys.executable, "-m", "roughgas", "bench", "--dim", "2", "--particles",
                        "300", "--observables", "nonsense"], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1 and "nonsense" in p.stderr
