"""roughgas: event-driven simulation and kinetic theory of freely cooling rough granular gases.

Units, everywhere: m = 1, particle diameter 2a = 1, k_B = 1, T_tr(0) = 1 at the quench; time in
units of 2a sqrt(m / T_tr(0)).  See README.md.
"""
__version__ = "0.1.0"
