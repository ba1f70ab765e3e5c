"""Scenes: valid ones round-trip, invalid ones never load and say what is wrong."""
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from roughgas.core.scene import Scene, SceneError, load_scene, max_volume_fraction, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]


@st.composite
def valid_scenes(draw):
    dim = draw(st.sampled_from([2, 3]))
    N = draw(st.integers(2, 5000))
    # a density the lattice can hold at this N, and a box longer than 2 diameters
    rho = draw(st.floats(1e-4, min(0.3, 0.99 * max_volume_fraction(dim, N))))
    d = dict(dimension=dim, particles=N, volume_fraction=rho,
             restitution=draw(st.floats(0, 1)), tangential_restitution=draw(st.floats(-1, 1)),
             inertia=draw(st.floats(0.01, 1)), contact_time=draw(st.floats(0, 1e3)),
             seed=draw(st.integers(0, 2 ** 63 - 1)), equilibration=draw(st.floats(0, 100)),
             observables=draw(st.sampled_from([[], ["kurtosis"]])),
             stop=dict(temperature=draw(st.floats(1e-14, 1)),
                       collisions_per_particle=draw(st.floats(1e-3, 1e9)),
                       time=draw(st.floats(1e-3, 1e12))),
             sampling=dict(first=draw(st.floats(1e-6, 10)), per_decade=draw(st.integers(1, 100))))
    try:
        scene_from_dict(d)
    except SceneError as e:  # only a too-small box may refuse here
        assert "box" in str(e)
        d["particles"] = 5000
    return d


@given(d=valid_scenes())
def test_valid_scenes_round_trip_through_toml(d, tmp_path_factory):
    s = scene_from_dict(d)
    p = tmp_path_factory.mktemp("s") / "scene.toml"
    p.write_text(s.to_toml())
    assert load_scene(p) == s


BAD = [
    ("restitution", 1.5, "restitution"), ("restitution", -0.1, "restitution"),
    ("tangential_restitution", 1.01, "tangential_restitution"),
    ("tangential_restitution", -2, "tangential_restitution"),
    ("particles", 1, "particles"), ("particles", 10.5, "particles"), ("particles", "ten", "particles"),
    ("dimension", 4, "dimension"), ("volume_fraction", 0.0, "volume_fraction"),
    ("volume_fraction", 0.9, "volume_fraction"), ("inertia", 0.0, "inertia"),
    ("contact_time", -1.0, "contact_time"), ("seed", -3, "seed"), ("equilibration", "x", "equilibration"),
    ("observables", ["entropy"], "observables"), ("restitution", True, "restitution"),
    ("restitution", float("nan"), "restitution"), ("colour", "red", "colour"),
]


@pytest.mark.parametrize("key,value,named", BAD)
def test_invalid_fields_are_refused_by_name(key, value, named):
    d = dict(dimension=2, particles=100, volume_fraction=0.2)
    d[key] = value
    with pytest.raises(SceneError) as e:
        scene_from_dict(d)
    assert named in str(e.value)
    if key != "colour":  # the message names the offending value (the element of a list)
        shown = value[0] if isinstance(value, list) else value
        assert repr(shown)[:6] in str(e.value) or str(shown)[:6] in str(e.value)


# valid ranges (lo, hi, lower bound open)
RANGES = {"restitution": (0.0, 1.0, False), "tangential_restitution": (-1.0, 1.0, False),
          "volume_fraction": (0.0, max_volume_fraction(3, 100), True), "inertia": (0.0, 1.0, True)}


def _valid(x, lo, hi, lo_open):
    return (lo < x if lo_open else lo <= x) and x <= hi


@given(st.sampled_from(sorted(RANGES)), st.data())
def test_random_invalid_values_never_load(key, data):
    lo, hi, lo_open = RANGES[key]
    value = data.draw(st.one_of(
        st.floats(allow_nan=True).filter(lambda x: math.isnan(x) or not _valid(x, lo, hi, lo_open)),
        st.text(max_size=5), st.booleans(), st.lists(st.floats(0, 1), max_size=2)))
    d = dict(dimension=3, particles=100, volume_fraction=0.1)
    d[key] = value
    with pytest.raises(SceneError):
        scene_from_dict(d)


def test_required_fields_and_sub_tables():
    with pytest.raises(SceneError, match="volume_fraction"):
        scene_from_dict(dict(dimension=2, particles=10))
    with pytest.raises(SceneError, match="stop.temprature"):
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1, stop={"temprature": 1}))
    with pytest.raises(SceneError, match="sampling.per_decade"):
        scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1, sampling={"per_decade": 0}))


def test_unreachable_density_is_refused_with_the_limit():
    with pytest.raises(SceneError, match="at most"):
        scene_from_dict(dict(dimension=3, particles=100, volume_fraction=max_volume_fraction(3) + 0.01))
    # N = 100 in 3D needs 5^3 = 125 sites: the limit is 100/125 of the simple-cubic one
    lim = max_volume_fraction(3, 100)
    assert abs(lim - 0.8 * max_volume_fraction(3)) < 1e-12
    scene_from_dict(dict(dimension=3, particles=100, volume_fraction=lim * (1 - 1e-9)))
    with pytest.raises(SceneError, match="5\\^3 sites"):
        scene_from_dict(dict(dimension=3, particles=100, volume_fraction=lim * (1 + 1e-6)))


def test_overrides_and_file_errors(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("dimension = 2\nparticles = 100\nvolume_fraction = 0.2\n")
    s = load_scene(p, ["restitution=0.6", "stop.temperature=1e-4", "tangential_restitution=-1"])
    assert (s.restitution, s.stop.temperature, s.tangential_restitution) == (0.6, 1e-4, -1.0)
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("dimension = = 2")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(tmp_path / "bad.toml")
    with pytest.raises(SceneError, match="key=value"):
        load_scene(p, ["restitution"])


def test_effects_are_derived():
    e = scene_from_dict(dict(dimension=3, particles=100, volume_fraction=0.1, restitution=1.0,
                             tangential_restitution=-1.0)).effects()
    assert (e.rotation, e.normal_dissipation, e.tangential_dissipation, e.contact_time_model) == \
        (False, False, False, False)
    e = scene_from_dict(dict(dimension=2, particles=100, volume_fraction=0.1, restitution=0.9,
                             tangential_restitution=0.3, contact_time=1e-6,
                             observables=["kurtosis"])).effects()
    assert (e.rotation, e.normal_dissipation, e.tangential_dissipation, e.contact_time_model) == \
        (True, True, True, True)
    assert e.observables == ("kurtosis",)


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_scenes_load(path):
    s = load_scene(path)
    assert isinstance(s, Scene)


def test_paper_systems_are_shipped():
    want = {"2d_large": (2, 99856, 0.25), "2d_small": (2, 198, 0.25), "2d_dilute": (2, 198, 0.01),
            "3d_medium": (3, 1331, 0.087), "3d_dilute": (3, 4096, 0.0021),
            "3d_large": (3, 68921, 0.0023), "3d_dense": (3, 54872, 0.23)}
    for name, (dim, N, rho) in want.items():
        s = load_scene(ROOT / "scenes" / f"{name}.toml")
        assert (s.dimension, s.particles, s.volume_fraction) == (dim, N, rho)
