"""Ctrl-C is answered within a second or two, also while the kernels compile."""
import os
import signal
import subprocess
import sys
import time


def test_ctrl_c_during_compilation_is_answered_at_once(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}  # nothing compiled yet
    p = subprocess.Popen([sys.executable, "-m", "roughgas", "run", "--out", str(tmp_path / "o"),
                          "--quiet", "--set", "particles=500", "--set", "contact_time=1e-3"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    t0 = time.time()
    while not (tmp_path / "o" / "scene.toml").exists():
        assert p.poll() is None, p.communicate()
        assert time.time() - t0 < 60
        time.sleep(0.05)
    time.sleep(0.5)
    assert p.poll() is None, "the run finished before it could be interrupted"
    t1 = time.time()
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)
    answered = time.time() - t1
    assert p.returncode == 130, err
    assert answered < 3.0, answered
    lines = [x for x in err.strip().splitlines() if x.startswith("roughgas")]
    assert len(lines) == 1 and "interrupted" in lines[0], err
    assert not (tmp_path / "o" / "energies.csv").exists()
