"""A scene: one frozen dataclass that fully specifies one run, loaded from TOML.

Every invalid field is refused with a :class:`SceneError` that names the field, the value and
what is allowed.  A scene also derives its *effects* (:meth:`Scene.effects`): the pieces of
physics and the observables the engines must compile and run, and nothing else.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .observables import OBSERVABLES
from .units import default_inertia, number_density

__all__ = ["Scene", "SceneError", "Effects", "load_scene", "scene_from_dict", "OBSERVABLES",
           "parse_override", "max_volume_fraction", "read_text_file"]



class SceneError(ValueError):
    """An invalid scene; the message names the field, the value and what is allowed."""


LATTICE_GAP = 1e-6  # smallest gap between lattice neighbours, in diameters


def lattice_sites_per_side(dim: int, particles: int) -> int:
    """n = ceil(N^(1/D)): the initial lattice has n^D >= N sites."""
    n = max(1, int(round(particles ** (1.0 / dim))) - 1)
    while n ** dim < particles:
        n += 1
    return n


def max_volume_fraction(dim: int, particles: int | None = None) -> float:
    """The densest state the initial placement reaches: N of the n^D sites of a square (2D) or
    simple-cubic (3D) lattice, n = ceil(N^(1/D)), with a gap of 1e-6 diameters, melted by the
    elastic equilibration.  Without N: the limit of large N."""
    gap = 1.0 + LATTICE_GAP
    per_site = math.pi / 4.0 if dim == 2 else math.pi / 6.0
    if particles is None:
        return per_site / gap ** dim
    n = lattice_sites_per_side(dim, particles)
    return particles * per_site / (n * gap) ** dim


@dataclass(frozen=True)
class Stop:
    """The run ends at the first of these that is reached."""
    temperature: float = 1e-3
    collisions_per_particle: float = 1e4
    time: float = 1e9


@dataclass(frozen=True)
class Sampling:
    """Sample times t = 0 and t_k = first * 10**(k / per_decade), k = 0, 1, ..."""
    first: float = 0.01
    per_decade: int = 10


@dataclass(frozen=True)
class Effects:
    """What a scene asks the engines to simulate; derived, never set by hand."""
    dimension: int
    rotation: bool               # beta > -1: spins exist and change
    normal_dissipation: bool     # r < 1
    tangential_dissipation: bool  # |beta| < 1
    contact_time_model: bool     # t_c > 0
    observables: tuple[str, ...]
    #: Walton's Coulomb friction (a ``friction`` field and rotation): the law
    #: "coulomb_friction" of roughgas.core.collision is compiled in, and only then
    coulomb_friction: bool = False

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Scene:
    """One run.  Units: m = 1, diameter 2a = 1, T_tr(0) = 1 (see README, "Units")."""
    dimension: int
    particles: int
    volume_fraction: float
    restitution: float = 0.99
    tangential_restitution: float = 0.0
    inertia: float | None = None   # None: the default of the dimension, 1/2 in 2D, 2/5 in 3D
    contact_time: float = 0.0
    #: the Coulomb friction coefficient mu >= 0 (inf allowed: always sticking); None, the
    #: default, is the paper's constant-beta model.  With it, tangential_restitution is the
    #: sticking beta0 of beta = min(beta0, -1 + mu (1 + r)(1 + 1/q) |g_n|/|g_t|)
    friction: float | None = None
    seed: int = 1
    equilibration: float = 20.0
    observables: tuple[str, ...] = ()
    stop: Stop = field(default_factory=Stop)
    sampling: Sampling = field(default_factory=Sampling)

    def __post_init__(self):
        # a default derived from other fields stays derived: it is not written by to_dict(), so
        # that replace() or a sweep that changes the dimension derives it again (DERIVED)
        derived = self.inertia is None
        object.__setattr__(self, "_derived", ("inertia",) if derived else ())
        if derived:
            object.__setattr__(self, "inertia", default_inertia(self.dimension) if self.dimension in (2, 3) else 0.5)
        _validate(self)

    # ---- derived ------------------------------------------------------------------------------
    @property
    def q(self) -> float:
        return float(self.inertia)

    @property
    def box_length(self) -> float:
        """L with V = L^D = N / (N/V)."""
        return (self.particles / number_density(self.dimension, self.volume_fraction)) ** (1.0 / self.dimension)

    def effects(self) -> Effects:
        return Effects(
            dimension=self.dimension,
            rotation=self.tangential_restitution > -1.0,
            normal_dissipation=self.restitution < 1.0,
            tangential_dissipation=abs(self.tangential_restitution) < 1.0,
            contact_time_model=self.contact_time > 0.0,
            observables=tuple(self.observables),
            # with beta0 = -1 no contact has a tangential impulse: the law is the smooth one
            coulomb_friction=self.friction is not None and self.tangential_restitution > -1.0,
        )

    def sample_times(self, t_max: float | None = None) -> list[float]:
        """t = 0, then t_k = first * 10**(k/per_decade) up to min(t_max, stop.time)."""
        t_end = self.stop.time if t_max is None else min(t_max, self.stop.time)
        times, k = [0.0], 0
        while True:
            t = self.sampling.first * 10.0 ** (k / self.sampling.per_decade)
            if t > t_end:
                return times
            times.append(t)
            k += 1

    @property
    def derived_fields(self) -> tuple[str, ...]:
        """The fields left to their default derived from other fields (today: ``inertia``,
        derived from ``dimension``).  They compare like given ones (a scene's equality is its
        physics) but :meth:`to_dict` leaves them out, so that they are derived again wherever
        the scene is rebuilt with another dimension."""
        return getattr(self, "_derived", ())

    def to_dict(self, resolved: bool = False) -> dict:
        """The scene as a TOML-shaped dict.  A field whose value is derived from other fields
        (:attr:`derived_fields`) is left out, unless ``resolved``: then every field has its
        value, as the physics uses it."""
        d = dataclasses.asdict(self)
        d["observables"] = list(self.observables)
        if d["friction"] is None:   # absent: the paper's model (and a TOML file has no None)
            del d["friction"]
        if not resolved:
            for name in self.derived_fields:
                d.pop(name, None)
        return d

    def to_toml(self) -> str:
        import tomli_w
        text = tomli_w.dumps(self.to_dict())
        if "inertia" in self.derived_fields:
            text = (f"# inertia = {self.inertia!r}: the default for {self.dimension}D, derived from "
                    "the dimension\n") + text
        return text

    def replace(self, **changes) -> "Scene":
        """A new scene with these fields changed; a derived default (:attr:`derived_fields`)
        is derived again from the new fields (``replace(dimension=3)`` gives q = 2/5)."""
        return scene_from_dict({**self.to_dict(), **changes})

    def differences(self, other: "Scene") -> list[tuple[str, Any, Any]]:
        """The fields in which two scenes differ, as (name, this value, other value), with
        dotted names for stop.* and sampling.*; empty when ``self == other``."""
        a, b = _flat(self.to_dict(resolved=True)), _flat(other.to_dict(resolved=True))
        return [(k, a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


# ---- validation -----------------------------------------------------------------------------
_TOP = {f.name for f in dataclasses.fields(Scene)}
_SUB = {"stop": {f.name for f in dataclasses.fields(Stop)},
        "sampling": {f.name for f in dataclasses.fields(Sampling)}}
_REQUIRED = ("dimension", "particles", "volume_fraction")


def _fail(name, value, allowed):
    raise SceneError(f"scene field '{name}' = {value!r}: {allowed}")


def _number(name, value, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(name, value, f"must be {'an integer' if integer else 'a number'}")
    if integer and not isinstance(value, int):
        if not (isinstance(value, float) and value.is_integer()):
            _fail(name, value, "must be an integer")
    if not math.isfinite(value):
        _fail(name, value, "must be finite")
    if lo is not None and (value < lo or (lo_open and value == lo)) or \
            hi is not None and (value > hi or (hi_open and value == hi)):
        lo_s = "(" if lo_open else "["
        hi_s = ")" if hi_open else "]"
        _fail(name, value, f"must be in {lo_s}{'-inf' if lo is None else f'{lo:g}'}, "
                           f"{'inf' if hi is None else f'{hi:g}'}{hi_s}")


def _validate(s: Scene):
    if isinstance(s.dimension, bool) or s.dimension not in (2, 3):
        _fail("dimension", s.dimension, "must be 2 (disks) or 3 (spheres)")
    _number("particles", s.particles, lo=2, integer=True)
    _number("volume_fraction", s.volume_fraction, lo=0.0, lo_open=True)
    if isinstance(s.particles, int) and s.particles >= 2:
        vmax = max_volume_fraction(s.dimension, s.particles)
        if s.volume_fraction > vmax:
            n = lattice_sites_per_side(s.dimension, s.particles)
            _fail("volume_fraction", s.volume_fraction,
                  f"the initial placement ({'square' if s.dimension == 2 else 'simple-cubic'} "
                  f"lattice of {n}^{s.dimension} sites) reaches at most {vmax:.6f} for "
                  f"N = {s.particles} in {s.dimension}D")
    _number("restitution", s.restitution, 0.0, 1.0)
    _number("tangential_restitution", s.tangential_restitution, -1.0, 1.0)
    _number("inertia", s.inertia, 0.0, 1.0, lo_open=True)
    _number("contact_time", s.contact_time, lo=0.0)
    if s.friction is not None:
        f = s.friction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or math.isnan(f) or f < 0.0:
            _fail("friction", f, "the Coulomb friction coefficient mu must be a number >= 0 "
                                 "(inf: always sticking; leave the field out for the paper's "
                                 "constant-beta model)")
    _number("seed", s.seed, lo=0, hi=2 ** 63 - 1, integer=True)
    _number("equilibration", s.equilibration, lo=0.0)
    if not isinstance(s.observables, tuple) or not all(isinstance(o, str) for o in s.observables):
        _fail("observables", s.observables, "must be a list of names")
    for o in s.observables:
        if o not in OBSERVABLES:
            _fail("observables", o, f"unknown observable; known: {', '.join(sorted(OBSERVABLES))}")
        dims = OBSERVABLES[o].dimensions
        if s.dimension not in dims:
            _fail("observables", o, f"is defined only in {' and '.join(f'{d}D' for d in dims)}, "
                                    f"not for a {s.dimension}D scene")
    if len(set(s.observables)) != len(s.observables):
        _fail("observables", list(s.observables), "must not repeat a name")
    _number("stop.temperature", s.stop.temperature, lo=0.0, hi=1.0, lo_open=True)
    _number("stop.collisions_per_particle", s.stop.collisions_per_particle, lo=0.0, lo_open=True)
    _number("stop.time", s.stop.time, lo=0.0, lo_open=True)
    _number("sampling.first", s.sampling.first, lo=0.0, lo_open=True)
    _number("sampling.per_decade", s.sampling.per_decade, lo=1, hi=1000, integer=True)
    # the run ends at the first sample with T <= stop.temperature, which lies below it by up to
    # the factor 10^(2/per_decade) by which T ~ t^-2 falls from one sample to the next (at
    # most: a cooling rate that is constant, or falls, cools more slowly); 4 for margin
    floor = 4.0 * sys.float_info.min * 10.0 ** (2.0 / s.sampling.per_decade)
    if s.stop.temperature < floor:
        _fail("stop.temperature", s.stop.temperature,
              f"is below {floor:.4g}: the last sample (T up to 10^(2/per_decade) below "
              f"stop.temperature, per_decade = {s.sampling.per_decade}) could fall below the "
              f"smallest normal float64, {sys.float_info.min:.4g}, and T would be written with "
              "fewer than 53 significant bits")
    L = s.box_length
    if L <= 2.0:
        _fail("particles", s.particles,
              f"gives a box of side L = {L:.4g} diameters at volume fraction {s.volume_fraction:g}; "
              "the periodic box must be longer than 2 diameters (use more particles)")


def scene_from_dict(d: dict[str, Any]) -> Scene:
    """Build and validate a Scene from a (TOML-shaped) dict."""
    if not isinstance(d, dict):
        raise SceneError(f"a scene must be a table of fields, got {type(d).__name__}")
    unknown = sorted(set(d) - _TOP)
    if unknown:
        raise SceneError(f"unknown scene field '{unknown[0]}'; known fields: {', '.join(sorted(_TOP))}")
    for k in _REQUIRED:
        if k not in d:
            raise SceneError(f"scene field '{k}' is required")
    kw = dict(d)
    for sub, cls in (("stop", Stop), ("sampling", Sampling)):
        v = kw.get(sub, {})
        if isinstance(v, (Stop, Sampling)):
            continue
        if not isinstance(v, dict):
            _fail(sub, v, "must be a table")
        bad = sorted(set(v) - _SUB[sub])
        if bad:
            raise SceneError(f"unknown scene field '{sub}.{bad[0]}'; known: "
                             f"{', '.join(sub + '.' + x for x in sorted(_SUB[sub]))}")
        for name, value in v.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                _fail(f"{sub}.{name}", value, "must be a number")
        kw[sub] = cls(**v)
    for name in ("particles", "seed", "dimension"):
        if isinstance(kw.get(name), float) and kw[name].is_integer():
            kw[name] = int(kw[name])
    if isinstance(kw["sampling"].per_decade, float) and kw["sampling"].per_decade.is_integer():
        kw["sampling"] = Sampling(kw["sampling"].first, int(kw["sampling"].per_decade))
    obs = kw.get("observables", ())
    if isinstance(obs, (list, tuple)):
        kw["observables"] = tuple(obs)
    for name in ("volume_fraction", "restitution", "tangential_restitution", "inertia",
                 "contact_time", "equilibration", "friction"):
        v = kw.get(name)
        if isinstance(v, int) and not isinstance(v, bool):
            kw[name] = float(v)
    for name in ("particles", "seed", "dimension"):
        v = kw.get(name)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
            _fail(name, v, "must be an integer")
    for name in ("volume_fraction", "restitution", "tangential_restitution", "inertia",
                 "contact_time", "equilibration"):
        v = kw.get(name)
        if v is not None and not (isinstance(v, float) and not isinstance(v, bool)):
            _fail(name, v, "must be a number")
    return Scene(**kw)


def load_scene(path: str | Path, overrides: list[str] | None = None) -> Scene:
    """Load a TOML scene file, apply ``--set key=value`` overrides, validate."""
    p = Path(path)
    text = read_text_file(p, "scene file")
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"scene file {p} is not valid TOML: {e}") from None
    for item in overrides or ():
        key, value = parse_override(item)
        _set_path(d, key, value)
    return scene_from_dict(d)


def read_text_file(p: Path, what: str) -> str:
    """The text of a UTF-8 file; a SceneError in one line if it is missing, unreadable or not
    UTF-8."""
    try:
        data = Path(p).read_bytes()
    except FileNotFoundError:
        raise SceneError(f"{what} not found: {p}") from None
    except IsADirectoryError:
        raise SceneError(f"{what} {p} is a folder, not a file") from None
    except OSError as e:
        raise SceneError(f"cannot read {what} {p}: {e.strerror or e}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(f"{what} {p} is not UTF-8 text (byte {e.start}: {data[e.start:e.start + 1]!r}); "
                         "TOML files must be UTF-8") from None


def parse_override(item: str):
    """'restitution=0.6' -> ('restitution', 0.6); the value is read as a TOML value, and a bare
    word that is not TOML is taken as a string."""
    if "=" not in item:
        raise SceneError(f"--set takes key=value, got {item!r}")
    key, raw = item.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def _set_path(d: dict, key: str, value):
    parts = key.split(".")
    if len(parts) > 2 or (len(parts) == 2 and parts[0] not in _SUB):
        raise SceneError(f"unknown scene field '{key}'")
    if len(parts) == 2:
        sub = d.setdefault(parts[0], {})
        if not isinstance(sub, dict):
            _fail(parts[0], sub, "must be a table")
        sub[parts[1]] = value
    else:
        d[key] = value
