"""Fast against reference, event for event, for the first 2*10^4 collisions: the README says the
engines are identical bit for bit (same operations, same order), so this asserts exactly that:
the same pairs in the same order, every collision time equal (relative difference 0.0, not
1e-10), and byte-identical energies.csv."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roughgas.core.scene import scene_from_dict
from roughgas.verification.crosscheck import compare_engines

COLLISIONS = 20_000
CASES = {
    "2d-rough-dissipative": dict(dimension=2, particles=200, volume_fraction=0.25, restitution=0.9,
                                 tangential_restitution=0.3),
    "3d-rough-dissipative": dict(dimension=3, particles=300, volume_fraction=0.2, restitution=0.8,
                                 tangential_restitution=-0.5),
    "3d-smooth-elastic": dict(dimension=3, particles=500, volume_fraction=0.1, restitution=1.0,
                              tangential_restitution=-1.0),
    "2d-rough-elastic": dict(dimension=2, particles=2, volume_fraction=0.25, restitution=1.0,
                             tangential_restitution=1.0),
    "3d-dilute-large-cells": dict(dimension=3, particles=400, volume_fraction=0.004, restitution=0.95,
                                  tangential_restitution=0.5),
    # 2D dilute: cells of about one particle (fast.engine.cell_occupancy), 19 per side
    "2d-dilute-large-cells": dict(dimension=2, particles=400, volume_fraction=0.01, restitution=0.95,
                                  tangential_restitution=0.3),
    "2d-tc-model": dict(dimension=2, particles=200, volume_fraction=0.4, restitution=0.3,
                        tangential_restitution=0.0, contact_time=0.01),
    "3d-smooth-dissipative-tc": dict(dimension=3, particles=150, volume_fraction=0.25,
                                     restitution=0.9, tangential_restitution=-1.0, contact_time=0.005),
}


def check(d):
    d = {**d, "stop": {"temperature": 1e-12, "time": 1e12}}
    r = compare_engines(scene_from_dict(d), COLLISIONS)
    assert r.same_pairs, (r.first_mismatch, r.fast_mismatch_event, r.reference_mismatch_event)
    assert r.fast_collisions == r.reference_collisions == r.collisions_compared
    assert r.time_mismatches == 0 and r.max_time_rel == 0.0, (r.time_mismatches, r.max_time_rel)
    assert r.identical_energies_csv, r.max_energies_rel
    assert r.max_energies_rel == 0.0
    assert r.passed()
    return r


@pytest.mark.parametrize("name", sorted(CASES))
def test_engines_agree_event_for_event(name):
    r = check(CASES[name])
    assert r.collisions_compared == COLLISIONS


@settings(max_examples=3)
@given(dim=st.sampled_from([2, 3]), N=st.integers(2, 500), rho=st.floats(0.01, 0.25),
       r=st.floats(0.5, 1.0), beta=st.floats(-1.0, 1.0), tc=st.sampled_from([0.0, 1e-3]),
       seed=st.integers(0, 2 ** 31))
def test_engines_agree_on_generated_scenes(dim, N, rho, r, beta, tc, seed):
    check(dict(dimension=dim, particles=max(N, 30 if dim == 3 else 2), volume_fraction=rho,
               restitution=r, tangential_restitution=beta, contact_time=tc, seed=seed))


def test_kernels_never_index_out_of_bounds(tmp_path):
    """The compiled variants (rotation with the t_c model in cells; smooth all-pairs for a tiny
    box) rerun with numba's bounds checking, in a fresh process with its own numba cache."""
    import os
    import subprocess
    import sys
    code = (
        "from roughgas.core.scene import scene_from_dict\n"
        "from roughgas.verification.crosscheck import compare_engines\n"
        "for d in [dict(dimension=2, particles=100, volume_fraction=0.4, restitution=0.3,"
        " tangential_restitution=0.2, contact_time=0.01),"
        " dict(dimension=3, particles=4, volume_fraction=0.05, restitution=0.9,"
        " tangential_restitution=-1.0)]:\n"
        "    d['stop'] = {'temperature': 1e-12, 'time': 1e12}\n"
        "    assert compare_engines(scene_from_dict(d), 2000).passed()\n")
    env = {**os.environ, "ROUGHGAS_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
