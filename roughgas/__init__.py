"""roughgas: event-driven simulation and kinetic theory of freely cooling rough granular gases.

Units, everywhere: m = 1, particle diameter 2a = 1, k_B = 1, T_tr(0) = 1 at the quench; time in
units of 2a sqrt(m / T_tr(0)) (:mod:`roughgas.core.units`).

The public API, for scripts and notebooks::

    import roughgas
    scene = roughgas.load_scene("scenes/2d_small.toml", ["restitution=0.9"])  # or load_scene()
    traj = roughgas.run(scene, engine="fast")          # a Trajectory: .samples, .metadata
    table = roughgas.run_ensemble(scene, seeds=range(1, 9), out="out/ens")
    theory = roughgas.solve_theory(2, 0.9, 0.0, tau=[1, 10, 100])

Subpackages: :mod:`roughgas.core` (scene, units, physics, engine interface, observables),
:mod:`roughgas.reference` and :mod:`roughgas.fast` (the engines), :mod:`roughgas.theory`,
:mod:`roughgas.verification`.  The names below are imported on first use, so that
``import roughgas`` stays cheap.
"""
from ._version import __version__

__all__ = ["__version__", "load_scene", "default_scene", "run", "run_ensemble", "solve_theory",
           "Scene", "Trajectory", "SceneError", "ENGINES"]

_LAZY = {
    "load_scene": ("roughgas.api", "load_scene"),
    "default_scene": ("roughgas.api", "default_scene"),
    "run": ("roughgas.runner", "run"),
    "run_ensemble": ("roughgas.ensemble", "run_ensemble"),
    "solve_theory": ("roughgas.theory", "solve"),
    "Scene": ("roughgas.core.scene", "Scene"),
    "SceneError": ("roughgas.core.scene", "SceneError"),
    "Trajectory": ("roughgas.core.trajectory", "Trajectory"),
    "ENGINES": ("roughgas.engines", "ENGINES"),
}


def __getattr__(name):
    if name in _LAZY:
        import importlib
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'roughgas' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
