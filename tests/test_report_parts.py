"""The report's planning is cheap and its cost model's collision clock is the theory's; figure
labels are formatted as a reader expects."""
import math
import time

import numpy as np
import pytest

from roughgas import theory
from roughgas.theory.solve import exact_state_at_s
from roughgas.verification.report import make_plan
from roughgas.verification.report.plan import collision_clock, estimate
from roughgas.verification.report.figures import point_label


def test_planning_the_paper_scale_is_cheap_and_gives_a_finite_estimate(tmp_path):
    t0 = time.perf_counter()
    plan = make_plan("paper", tmp_path / "never")
    coll, seconds = estimate(plan.tasks, jobs=2)
    took = time.perf_counter() - t0
    assert took < 10.0, took
    assert len(plan.tasks) > 400
    assert math.isfinite(coll) and coll > 0 and math.isfinite(seconds) and seconds > 0
    assert not (tmp_path / "never").exists()   # planning writes nothing


@pytest.mark.parametrize("dim,r,beta,a_tau", [(2, 0.99, 0.0, 1e3), (2, 0.99, -1.0, 1e3), (3, 0.2, -0.9, 1e5),
                                              (3, 0.99, 0.9, 1e3), (2, 0.3, -1.0, 30.0), (3, 0.99, -0.9, 1e-2)])
def test_the_collision_clock_lands_on_the_theorys_temperature(dim, r, beta, a_tau):
    """s(tau) from the closed form: T(s(tau)) must be the exact solver's T(tau)."""
    c = theory.constants(dim, r, beta)
    tau = a_tau / c.A
    s = collision_clock(dim, r, beta, tau)
    assert 0 < s <= tau
    T_s = float(exact_state_at_s(c, 1.0, 0.0, s)[0])
    T_tau = float(theory.solve(dim, r, beta, [tau], solver="exact")["T"].iloc[0])
    assert T_s == pytest.approx(T_tau, rel=1e-5)


def test_elastic_smooth_clock_is_tau():
    assert collision_clock(3, 1.0, -1.0, 7.5) == pytest.approx(7.5, rel=1e-12)


def test_point_labels():
    assert point_label(50.0, 1.0) == "N=50, 1 seed"
    assert point_label(np.float64(3200), 4.0) == "N=3200, 4 seeds"
