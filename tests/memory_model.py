"""A test-only model with a memory state: an oscillator hitting a one-sided compliant stop whose
dissipation scales with the approach velocity of the impact (a Hunt-Crossley-type contact, as seed
001's contact force):

    x'' + 2 xi x' + x + k_c d (1 + beta x' / u) = F cos(Omega tau),   d = max(x - g, 0)

``u`` is the approach velocity ``x'`` at the instant the contact began (``x - g`` rising through 0):
a memory state, set at the crossing, constant otherwise. The contact force vanishes at ``d = 0``, so
the field is continuous and only the reset of ``u`` enters the variational equations.
"""

import numba
import numpy as np

from gearmodels.models.base import Model, ParamSet, State, rows, scalar

P = rows("xi", "k_c", "beta", "gap")
C = rows("force")
#: the approach velocity the contact damping is divided by is held above this
U_FLOOR = 0.1


@numba.njit(cache=True, nogil=True, inline="always")
def rhs(y, p, c):
    x, v, u = y
    depth = max(x - p[P.gap], 0.0)
    contact = p[P.k_c] * depth * (1.0 + p[P.beta] * v / max(u, U_FLOOR))
    return v, c[C.force] - 2.0 * p[P.xi] * v - x - contact, 0.0


@numba.njit(cache=True, nogil=True, inline="always")
def switching(y, p, c):
    return (y[0] - p[P.gap],)


@numba.njit(cache=True, nogil=True, inline="always")
def memory(y, p, c, k, rising):
    return y[0], y[1], y[1] if rising else y[2]


def fastest_rate(lanes):
    # in contact: stiffness 1 + k_c, damping 2 xi + k_c beta / U_FLOOR at most (its depth-weighted
    # part bounded by the same), out of contact the free oscillator
    damping = 2.0 * lanes["xi"] + lanes["k_c"] * lanes["beta"] / U_FLOOR
    return np.sqrt(1.0 + lanes["k_c"]) + damping


MODEL = Model(
    name="contact_memory",
    description="oscillator with a compliant stop whose damping scales with the impact velocity (test only)",
    source="tests (Hunt and Crossley 1975 form)",
    states=(State("x", "displacement"), State("v", "velocity"),
            State("u", "approach velocity at the start of the current contact", memory=True)),
    params=ParamSet((scalar("xi", 0.02, "damping ratio", lower=0.0), scalar("Omega", 1.0, "forcing frequency", lower=0.0,
                                                                            lower_open=True),
                     scalar("F", 0.0, "forcing amplitude"), scalar("k_c", 0.0, "stop stiffness", lower=0.0),
                     scalar("beta", 0.0, "impact-velocity damping factor", lower=0.0),
                     scalar("gap", 0.5, "gap to the stop"))),
    rhs=rhs,
    constant_rows=P,
    constants=lambda lanes: {row: lanes[row] for row in P._fields},
    table_rows=C,
    tables=lambda lanes, stages, start, end: {"force": lanes["F"] * np.cos(2.0 * np.pi * stages)},
    switching_phases=lambda lanes: np.empty((0, lanes["Omega"].size)),
    fastest_rate=fastest_rate,
    switching=switching,
    memory=memory,
)
