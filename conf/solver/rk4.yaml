# Fixed-step RK4, steps aligned with the stiffness wave's switching instants. The step settings
# (steps_per_period 256, transient_periods 300, kept_periods 100, divergence_bound 1e6: a lane whose
# state is non-finite or beyond it is marked diverged and stops alone, local_maxima_per_period 0:
# local maxima of x recorded per period, which seed 000's bifurcation diagrams plot) are declared
# once, with their ranges, in gearmodels/settings.py; set them here or on the command line.
method: rk4
# period detection on the Poincare samples: tolerance = rtol * per-period range of x + atol
max_period: 32
period_rtol: 1.0e-6
period_atol: 1.0e-9
