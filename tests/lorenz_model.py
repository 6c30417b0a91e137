"""Lorenz-63 as a test-only model: x' = sigma (y - x), y' = x (rho - z) - y, z' = x y - beta z.

It is autonomous; ``Omega`` is a dummy sampling frequency whose "forcing period" 2 pi / Omega is
the interval at which the integrator samples and the Lyapunov code renormalises. Its one table
row is unused (every model has a time-varying table).
"""

import numba
import numpy as np

from gearmodels.models.base import Model, ParamSet, State, rows, scalar

P = rows("sigma", "rho", "beta")


@numba.njit(cache=True, nogil=True, inline="always")
def rhs(y, p, c):
    x, v, z = y
    sigma, rho, beta = p
    return sigma * (v - x), x * (rho - z) - v, x * v - beta * z


@numba.njit(cache=True, nogil=True, inline="always")
def jacobian(y, p, c):
    x, v, z = y
    sigma, rho, beta = p
    return -sigma, sigma, 0.0, rho - z, -1.0, -x, v, x, -beta


MODEL = Model(
    name="lorenz63",
    description="Lorenz-63 (test only)",
    source="Lorenz (1963)",
    states=(State("x", "x"), State("y", "y"), State("z", "z")),
    params=ParamSet((scalar("sigma", 10.0, "Prandtl number"), scalar("rho", 28.0, "Rayleigh number ratio"),
                     scalar("beta", 8.0 / 3.0, "geometric factor"),
                     scalar("Omega", 2.0 * np.pi, "sampling frequency (period 2 pi / Omega)", lower=0.0,
                            lower_open=True))),
    rhs=rhs,
    constant_rows=P,
    constants=lambda lanes: {row: lanes[row] for row in P._fields},
    table_rows=rows("unused"),
    tables=lambda lanes, stages, start, end: {"unused": np.zeros(stages.shape)},
    switching_phases=lambda lanes: np.empty((0, lanes["Omega"].size)),
    # the infinity norm of the Jacobian over the attractor's box |x| <= 25, |y| <= 30, 0 <= z <= 55
    fastest_rate=lambda lanes: np.maximum(2.0 * lanes["sigma"], np.maximum(
        np.maximum(lanes["rho"], 55.0 - lanes["rho"]) + 26.0, 55.0 + lanes["beta"])),
    jacobian=jacobian,
)
