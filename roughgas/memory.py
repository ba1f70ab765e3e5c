"""Memory known before a run starts.

One abstraction: :func:`check` compares what runs will need at their peak
(:meth:`roughgas.core.engine.Engine.memory_estimate`: the engine's state and event queue, as
``roughgas bench`` measures them, and the transients of the start and of a sample) with what
this machine has available now (:func:`available_bytes`: MemAvailable of /proc/meminfo, and
the limit of the process's cgroup where one is set), and refuses a run that does not fit in one
line that gives both numbers, before anything is allocated or written.  The machine may be
shared with other jobs: what counts is what is available, not what is installed.
"""
from __future__ import annotations

from pathlib import Path

from .errors import UsageError

__all__ = ["available_bytes", "estimate", "check", "MemoryRefused", "describe", "fmt_bytes"]


#: runs that need less than this are not compared with the memory available
_PLENTY = 256 * 2 ** 20


class MemoryRefused(UsageError):
    """The runs would need more memory than is available here (exit code 2)."""


def fmt_bytes(b: float) -> str:
    for unit, k in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if b >= k:
            return f"{b / k:.3g} {unit}"
    return f"{b:.0f} B"


def _read_int(path: Path):
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _cgroup_room() -> int | None:
    """limit - usage of this process's memory cgroup (v2, else v1), or None without a limit."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
    except OSError:
        return None
    rooms = []
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, ctrl, rel = parts
        rel = rel.lstrip("/")
        if ctrl == "":                                   # v2
            for base in (Path("/sys/fs/cgroup") / rel, Path("/sys/fs/cgroup")):
                lim, use = _read_int(base / "memory.max"), _read_int(base / "memory.current")
                if lim is not None and use is not None:
                    rooms.append(lim - use)
                    break
        elif "memory" in ctrl.split(","):                # v1
            for base in (Path("/sys/fs/cgroup/memory") / rel, Path("/sys/fs/cgroup/memory")):
                lim = _read_int(base / "memory.limit_in_bytes")
                use = _read_int(base / "memory.usage_in_bytes")
                if lim is not None and use is not None:
                    if lim < 2 ** 60:                    # 'no limit' is a huge number
                        rooms.append(lim - use)
                    break
    return min(rooms) if rooms else None


def available_bytes() -> int:
    """Memory available to a new allocation here and now."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except OSError:
        pass
    if avail is None:          # not Linux: the physical memory
        import os
        try:
            avail = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            avail = 2 ** 62
    room = _cgroup_room()
    return max(0, min(avail, room) if room is not None else avail)


#: scene fields that do not change the size of the state (a run's seed, when it stops, what it samples)
_SIZE_FREE = ("seed", "stop", "sampling", "observables")


def estimate(scene, engine="fast") -> int:
    """Peak bytes one run of the scene adds to a process (Engine.memory_estimate); remembered
    per engine and scene up to the fields that do not change the size (the seeds of an
    ensemble, the runs of a report share one estimate)."""
    from .engines import engine_class
    cls = engine_class(engine) if isinstance(engine, str) else engine
    d = scene.to_dict()
    key = repr(sorted((k, v) for k, v in d.items() if k not in _SIZE_FREE))
    return _estimate(cls, key, scene)


_CACHE: dict = {}


def _estimate(cls, key, scene) -> int:
    if (cls, key) not in _CACHE:
        _CACHE[(cls, key)] = cls.memory_estimate(scene)
    return _CACHE[(cls, key)]


def describe(scene, engine="fast") -> str:
    """One line: bytes per particle of the state and event queue, the transients, the total."""
    from .engines import engine_class
    cls = engine_class(engine) if isinstance(engine, str) else engine
    state = cls.state_bytes_estimate(scene)
    total = state + scene.particles * cls.TRANSIENT_BYTES_PER_PARTICLE[scene.dimension]
    return (f"{state / scene.particles:.0f} bytes per particle of state and event queue, "
            f"{cls.TRANSIENT_BYTES_PER_PARTICLE[scene.dimension]} more at the start and the samples: "
            f"about {fmt_bytes(total)} for N = {scene.particles}; {fmt_bytes(available_bytes())} "
            f"available here now")


def check(scene, engine="fast", concurrent: int = 1, what: str = "the run") -> int:
    """Raise :class:`MemoryRefused` if ``concurrent`` runs of the scene at once would need more
    memory than is available; returns the estimate of one run."""
    need = estimate(scene, engine)
    if need * concurrent <= _PLENTY:
        return need     # far below any machine's memory: /proc is not read for every run
    have = available_bytes()
    if need * concurrent > have:
        times = f"{concurrent} runs at once x {fmt_bytes(need)}: " if concurrent > 1 else ""
        raise MemoryRefused(
            f"{what} needs about {fmt_bytes(need * concurrent)} ({times}N = {scene.particles}, "
            f"{need / scene.particles:.0f} bytes per particle with the {engine if isinstance(engine, str) else engine.name} "
            f"engine), more than the {fmt_bytes(have)} available here; nothing was started")
    return need
