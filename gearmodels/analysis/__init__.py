"""Nonlinear analyses of the models: period detection, motion classification, Lyapunov exponents,
periodic orbits (shooting, Floquet), continuation, basins and sweeps."""
