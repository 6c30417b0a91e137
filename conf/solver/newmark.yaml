# Implicit Newmark-beta, average acceleration (beta = 1/4, gamma = 1/2), with a Newton-Raphson
# iteration per step: unconditionally stable, so stiff supports (seed 004's 2e12 N/m) need no more
# steps than the forcing does. Second-order models only (gearmodels/solvers.py, docs/models.md).
defaults:
  - rk4
  - _self_
method: newmark
# each step iterates until the update of the accelerations is <= tolerance (1 + max |a|)
newton_tolerance: 1.0e-10
# a lane whose iteration has not converged by then is marked diverged
newton_iterations: 25
