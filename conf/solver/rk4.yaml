# Fixed-step RK4, steps aligned with the stiffness wave's switching instants.
method: rk4
steps_per_period: 256
transient_periods: 300
kept_periods: 100
# period detection on the Poincare samples: tolerance = rtol * per-period range of x + atol
max_period: 32
period_rtol: 1.0e-6
period_atol: 1.0e-9
# a lane whose state is non-finite or exceeds this bound is marked diverged and stops alone
divergence_bound: 1.0e6
# local maxima of x recorded per period (0: off); seed 000's bifurcation diagrams plot them
local_maxima_per_period: 0
