"""Gear physics: involute geometry, mesh stiffness, friction, backlash and the excitation, as plain
NumPy functions of gear data (no models, no kernels)."""
