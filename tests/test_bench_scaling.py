"""`roughgas bench --scaling` on a tiny grid: the CSV's columns, the PNG, finite positive rates."""
import csv
import math

from roughgas import bench


def test_scaling_writes_the_table_and_the_figure(tmp_path):
    rows = bench.scaling(tmp_path, grid=((2, 0.25),), sizes=(200, 400), seconds=0.05,
                         first_collisions=3000, repeats={},
                         fresh=False)  # in this process: quick (bench tests cover run_case)
    with open(tmp_path / "scaling.csv") as f:
        table = list(csv.DictReader(f))
    assert len(rows) == len(table) == 2
    header = list(table[0])
    assert tuple(header[:len(bench.SCALING_COLUMNS)]) == bench.SCALING_COLUMNS
    for k in ("cell_crossings_per_collision", "rss_bytes_per_particle", "ns_per_event"):
        assert k in header, k
    assert [int(r["particles"]) for r in table] == [200, 400]
    assert {(int(r["dimension"]), float(r["volume_fraction"])) for r in table} == {(2, 0.25)}
    for r in table:
        assert int(r["collisions"]) > 0
        for k in ("collisions_per_second", "collisions_per_second_chunk_median",
                  "ns_per_collision", "state_bytes_per_particle", "peak_rss_bytes"):
            v = float(r[k])
            assert math.isfinite(v) and v > 0, (k, v)
        assert math.isclose(float(r["ns_per_collision"]),
                            1e9 / float(r["collisions_per_second_chunk_median"]), rel_tol=1e-4)
    # the second point's collisions follow from the first point's rate (about `seconds` of work)
    assert int(table[1]["collisions"]) >= 1000
    png = tmp_path / "scaling.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "scaling.md").read_text().startswith("| D | phi | N |")


def test_cache_sizes_are_bytes():
    for level, n in bench.cache_sizes().items():
        assert level in (1, 2, 3, 4) and n > 0
