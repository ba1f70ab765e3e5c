"""Scene loading for scripts: a path, or the small embedded default scene."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from .core.scene import Scene, load_scene as _load_scene_file

__all__ = ["load_scene", "default_scene", "default_scene_path"]


def default_scene_path() -> Path:
    """The small embedded default scene (2D, N = 198, rho = 0.25, r = 0.99, beta = 0)."""
    return Path(str(resources.files("roughgas") / "scenes" / "default.toml"))


def load_scene(path: str | Path | None = None, overrides: list[str] | None = None, **fields) -> Scene:
    """A validated :class:`Scene` from a TOML file (default: the embedded default scene),
    with ``--set``-style overrides (``["restitution=0.9"]``) and/or fields as keywords
    (``restitution=0.9``, ``stop={"temperature": 1e-4}``)."""
    sc = _load_scene_file(default_scene_path() if path is None else path, overrides)
    return sc.replace(**fields) if fields else sc


def default_scene() -> Scene:
    """The small embedded default scene (2D, N = 198, rho = 0.25, r = 0.99, beta = 0)."""
    return load_scene()
