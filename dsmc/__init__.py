"""The DSMC engine: direct simulation Monte Carlo of the homogeneous Enskog-Boltzmann equation
(velocities and spins only, molecular chaos exactly, any distribution), behind the engine
interface of :mod:`roughgas.core.engine`."""
