"""Shared test configuration: the hypothesis profile and the one scaled-error helper."""
import os
import subprocess

import numpy as np
from hypothesis import HealthCheck, settings

# numba compile time and heyoka JIT time would otherwise count against hypothesis deadlines.
settings.register_profile("roughgas", deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", parent=settings.get_profile("roughgas"), derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "roughgas"))


def rel_err(actual, expected):
    """max |actual - expected| / |expected| over all entries; where expected is 0, |actual|
    must be 0 too (an exact zero is only matched by an exact zero)."""
    a = np.asarray(actual, float)
    e = np.asarray(expected, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(e != 0, np.abs(a - e) / np.abs(e), np.where(a == 0, 0.0, np.inf))
    return float(np.max(r)) if r.size else 0.0


def stderr_on_a_terminal(cmd, timeout=120):
    """Run cmd with its stderr on a pseudo-terminal (as a user sees it): (return code, text)."""
    import pty
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data.decode(errors="replace"))
    p.communicate(timeout=timeout)
    os.close(master)
    return p.returncode, "".join(chunks)
