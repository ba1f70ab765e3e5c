"""The core layer: what every engine and every application module shares.

Units (:mod:`.units`), the scene (:mod:`.scene`), the collision physics as plain scalar Python
that numba compiles (:mod:`.physics`), the collision model a scene selects (:mod:`.collision`),
the initial state (:mod:`.initial`), the engine interface (:mod:`.engine`), the observables
(:mod:`.observables`) and the trajectory a run returns (:mod:`.trajectory`).  Nothing here
imports an engine or the application layer (CLI, runner, ensembles, bench, report).
"""
