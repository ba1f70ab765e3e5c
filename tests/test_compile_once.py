"""Processes that start together on a cold cache compile each function once between them: the
others wait for it and load the machine code from the disk cache (roughgas.core.jit)."""
import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys
from numba.core import event
compiled = []
class Count(event.Listener):
    depth = 0
    def on_start(self, e):
        if Count.depth == 0:
            f = e.data["dispatcher"].py_func
            compiled.append(f"{f.__module__}.{f.__qualname__}")
        Count.depth += 1
    def on_end(self, e):
        Count.depth -= 1
event.register("numba:compile", Count())
from roughgas import api, runner
sc = api.load_scene(particles=200, tangential_restitution=-1.0, equilibration=1,
                    stop={"collisions_per_particle": 1.0, "temperature": 1e-2, "time": 1e9})
runner.run(sc, engine="dsmc")
print(json.dumps(compiled))
"""


def test_two_processes_on_a_cold_cache_compile_each_variant_once(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}   # nothing compiled yet
    procs = [subprocess.Popen([sys.executable, "-c", CHILD], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    compiled = [json.loads(o[0].strip().splitlines()[-1]) for o in outs]
    # the lock is per module but held per compilation: the two may share a module's functions
    # out between them (one waits while the other compiles one), but none is compiled by both
    run = [[f for f in c if f.startswith("roughgas_variant_dsmc_20") and f.endswith(".run")]
           for c in compiled]
    assert sorted(len(r) for r in run) == [0, 1], compiled   # the DSMC loop: by one of the two
    project = [[f for f in c if f.startswith("roughgas")] for c in compiled]
    assert all(len(set(p)) == len(p) for p in project), compiled
    assert not set(project[0]) & set(project[1]), compiled  # no function of the project twice


def test_a_file_system_without_locks_compiles_unlocked(tmp_path, monkeypatch):
    import errno

    from roughgas.core import jit

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(jit.fcntl, "flock", no_locks)
    lock = jit._CompileLock(lambda: tmp_path / "x.compile.lock")
    with lock:
        with lock:                      # re-entrant, as a callee compiled inside its caller
            assert lock.depth == 2 and lock.fd is None
    from numba.core.compiler_lock import global_compiler_lock
    assert lock.depth == 0
    assert not global_compiler_lock.is_locked()   # and released


def test_the_module_lock_is_taken_inside_numbas_compiler_lock(tmp_path, monkeypatch):
    """Every thread takes numba's compiler lock, then a module's: two threads of one process (a
    dask worker's) cannot each hold one of them and wait for the other."""
    from numba.core.compiler_lock import global_compiler_lock

    from roughgas.core import jit

    seen = []
    flock = jit.fcntl.flock

    def probe(fd, op):
        seen.append(global_compiler_lock.is_locked())
        return flock(fd, op)

    monkeypatch.setattr(jit.fcntl, "flock", probe)
    assert not global_compiler_lock.is_locked()
    lock = jit._CompileLock(lambda: tmp_path / "x.compile.lock")
    assert jit._locked_compile(lock, lambda sig: sig, "sig") == "sig"
    assert seen == [True]
    assert not global_compiler_lock.is_locked()
