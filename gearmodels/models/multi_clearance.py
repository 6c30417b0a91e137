"""Dimensionless 3-DOF spur-gear pair with gear backlash and bearing clearances (seed 003).

Relative mesh coordinate ``Y = Y_or + Y_1 - Y_2`` and the bearing displacements ``Y_1``, ``Y_2``
along the line of action, all over ``b_c``, time ``tau = omega_n t``, ``omega_n = sqrt(k_m/m_e)``:

    mesh = k(tau) f(Y, b(tau)) + 2 xi_m Y'                  (mesh force / (b_c m_e omega_n^2))
    Y_1'' = f_1 - mu_1 mesh - (w_1^2 f(Y_1, B_1) + 2 zeta_1 w_1 Y_1')
    Y_2'' = f_2 + mu_2 mesh - (w_2^2 f(Y_2, B_2) + 2 zeta_2 w_2 Y_2')
    Y''   = f_m + f_a cos(Omega tau + phi_a) + f_h Omega^2 cos(Omega tau + phi) - mesh + Y_1'' - Y_2''

with ``mu_i = m_e/m_i``, ``w_i^2 = k_i m_e/(m_i k_m)``, ``xi_m = xi sqrt(m_12/m_e)`` (eq. 7's mesh
damping, ``m_12 = m_1 m_2/(m_1 + m_2)``) and the backlash function f of eq. (14). The physical
values (SI) are parameters with seed 003 Table 1 defaults; :func:`derive` forms the groups.
Outputs: ``mesh``, the two bearing forces ``w_i^2 f(Y_i, B_i) + 2 zeta_i w_i Y_i'`` (over
``b_c m_i omega_n^2``) and the contact states. Derivation from eq. (9), assumptions and parameter
table: docs/models.md.
"""

from __future__ import annotations

import numba
import numpy as np

from gearmodels.physics.backlash import (BACKLASH_ALPHA, backlash_function, clearance_surfaces, contact_state,
                                         deflection, time_varying_backlash)
from gearmodels.physics.excitation import LOAD_PARAMS, apply_force_ratio, transmission_error_force
from gearmodels.physics.geometry import equivalent_mass
from gearmodels.models.base import (Contact, Model, Output, ParamSet, State, coefficients_at, distinct_lanes, rows,
                                    scalar)
from gearmodels.physics.stiffness import FOURIER_HARMONICS, check_fourier_harmonics, lanes_fourier_stiffness

# Table 1 of seed 003 (module and masses are lost in print): base radius 40 mm, pressure angle
# 20 deg, so pitch radius r_b / cos(20 deg); a solid disc I = m r_p^2 / 2 gives the mass
_INERTIA, _BASE_RADIUS, _PRESSURE_ANGLE = 8e-4, 0.040, np.radians(20.0)
_MASS = 2.0 * _INERTIA / (_BASE_RADIUS / np.cos(_PRESSURE_ANGLE))**2  # 0.883 kg

# the constant rows: the dimensionless groups of derive(), the bearing clearances and preloads
P = rows("mass_ratio_1", "mass_ratio_2", "xi_mesh", "support_w1_sq", "support_w2_sq", "support_c1", "support_c2",
         "b1", "b2", "f1", "f2")
# the time-varying rows: stiffness k(tau), torsional excitation, half backlash b(tau)
C = rows("stiffness", "force", "backlash")
# the contact forces: mesh and the two supports
Q = rows("mesh_force", "bearing_force_1", "bearing_force_2")


@numba.njit(cache=True, nogil=True, inline="always")
def quantities(y, p, c):
    x, v, x1, v1, x2, v2 = y
    return (c[C.stiffness] * deflection(x, c[C.backlash]) + 2.0 * p[P.xi_mesh] * v,
            p[P.support_w1_sq] * deflection(x1, p[P.b1]) + p[P.support_c1] * v1,
            p[P.support_w2_sq] * deflection(x2, p[P.b2]) + p[P.support_c2] * v2)


@numba.njit(cache=True, nogil=True, inline="always")
def rhs(y, p, c):
    v, v1, v2 = y[1], y[3], y[5]
    mesh, support1, support2 = quantities(y, p, c)
    a1 = p[P.f1] - p[P.mass_ratio_1] * mesh - support1
    a2 = p[P.f2] + p[P.mass_ratio_2] * mesh - support2
    return v, c[C.force] - mesh + a1 - a2, v1, a1, v2, a2


@numba.njit(cache=True, nogil=True, inline="always")
def jacobian(y, p, c):
    x, v, x1, v1, x2, v2 = y
    # slopes of the three backlash functions: 1 in contact, 0 inside the clearance
    km = c[C.stiffness] * (1.0 if abs(x) > c[C.backlash] else 0.0)
    k1 = p[P.support_w1_sq] * (1.0 if abs(x1) > p[P.b1] else 0.0)
    k2 = p[P.support_w2_sq] * (1.0 if abs(x2) > p[P.b2] else 0.0)
    cm = 2.0 * p[P.xi_mesh]
    mu1, mu2, c1, c2 = p[P.mass_ratio_1], p[P.mass_ratio_2], p[P.support_c1], p[P.support_c2]
    # rows of d(a1)/dy and d(a2)/dy, y = (x, v, x1, v1, x2, v2)
    a1 = (-mu1 * km, -mu1 * cm, -k1, -c1, 0.0, 0.0)
    a2 = (mu2 * km, mu2 * cm, 0.0, 0.0, -k2, -c2)
    return (0.0, 1.0, 0.0, 0.0, 0.0, 0.0,
            -km + a1[0] - a2[0], -cm + a1[1] - a2[1], a1[2], a1[3], -a2[4], -a2[5],
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            *a1,
            0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            *a2)


@numba.njit(cache=True, nogil=True, inline="always")
def switching(y, p, c):
    # the gear backlash and both bearing clearances
    return (clearance_surfaces(y[0], c[C.backlash]) + clearance_surfaces(y[2], p[P.b1])
            + clearance_surfaces(y[4], p[P.b2]))


PARAMS = ParamSet((
    scalar("xi", 0.05, "mesh damping ratio (eq. 7)", lower=0.0, symbol=r"$\xi$"),
    scalar("xi_support", None, "support damping ratio (null: xi)", lower=0.0, optional=True,
           symbol=r"$\xi_s$"),
    scalar("Omega", 1.0, "dimensionless meshing frequency", lower=0.0, lower_open=True,
           symbol=r"$\Omega$"),
    *LOAD_PARAMS,
    scalar("f_a", 0.0, "dimensionless torque-fluctuation amplitude", symbol=r"$f_a$"),
    scalar("phi_a", 0.0, "phase of the torque fluctuation", "rad"),
    scalar("b", 1.0, "dimensionless half gear backlash B", lower=0.0, symbol=r"$B$"),
    BACKLASH_ALPHA,
    scalar("bearing_clearance", 0.25, "dimensionless half bearing clearance of both bearings",
           lower=0.0, symbol=r"$B_i$"),
    scalar("b1", None, "half bearing clearance B_1 of the driving gear (null: bearing_clearance)",
           lower=0.0, optional=True, symbol=r"$B_1$"),
    scalar("b2", None, "half bearing clearance B_2 of the driven gear (null: bearing_clearance)",
           lower=0.0, optional=True, symbol=r"$B_2$"),
    scalar("f1", 0.15, "dimensionless radial preload -F_1 / (b_c m_1 omega_n^2)", symbol=r"$f_1$"),
    scalar("f2", 0.15, "dimensionless radial preload F_2 / (b_c m_2 omega_n^2)", symbol=r"$f_2$"),
    *FOURIER_HARMONICS,
    scalar("m1", float(_MASS), "mass of the driving gear", "kg", lower=0.0, lower_open=True),
    scalar("m2", float(_MASS), "mass of the driven gear", "kg", lower=0.0, lower_open=True),
    scalar("I1", _INERTIA, "moment of inertia of the driving gear", "kg m^2", lower=0.0, lower_open=True),
    scalar("I2", _INERTIA, "moment of inertia of the driven gear", "kg m^2", lower=0.0, lower_open=True),
    scalar("r1", _BASE_RADIUS, "base radius of the driving gear", "m", lower=0.0, lower_open=True),
    scalar("r2", _BASE_RADIUS, "base radius of the driven gear", "m", lower=0.0, lower_open=True),
    scalar("k_m", 2e8, "mean mesh stiffness", "N/m", lower=0.0, lower_open=True),
    scalar("k1", 1.2e9, "support stiffness of the driving gear", "N/m", lower=0.0, lower_open=True),
    scalar("k2", 1.2e9, "support stiffness of the driven gear", "N/m", lower=0.0, lower_open=True),
))


def derive(lanes):
    """Fill the overridable parameters and form the dimensionless groups from the SI values."""
    apply_force_ratio(lanes)
    for bearing in ("b1", "b2"):
        lanes[bearing] = np.where(np.isfinite(lanes[bearing]), lanes[bearing], lanes["bearing_clearance"])
    xi_support = np.where(np.isfinite(lanes["xi_support"]), lanes["xi_support"], lanes["xi"])
    m1, m2, r1, r2, i1, i2 = (lanes[k] for k in ("m1", "m2", "r1", "r2", "I1", "I2"))
    m_e = equivalent_mass(i1, i2, r1, r2)
    lanes["mass_ratio_1"] = m_e / m1
    lanes["mass_ratio_2"] = m_e / m2
    lanes["xi_mesh"] = lanes["xi"] * np.sqrt(m1 * m2 / (m1 + m2) / m_e)
    for i, m in ((1, m1), (2, m2)):
        w_sq = lanes[f"k{i}"] * m_e / (m * lanes["k_m"])
        lanes[f"support_w{i}_sq"] = w_sq
        lanes[f"support_c{i}"] = 2.0 * xi_support * np.sqrt(w_sq)
    return lanes


def linear_matrices(lanes, k=1.0, supports=(1.0, 1.0)):
    """Dimensionless mass-normalised damping and stiffness matrices ``(L, 3, 3)`` of the system
    with every clearance closed and mesh stiffness ``k``: ``X'' + C X' + K X = F`` for
    ``X = (Y, Y_1, Y_2)`` (seed 003 eqs. 15-16 with the couplings on the right states).
    ``supports`` scales the two support stiffnesses (0: that bearing inside its clearance)."""
    mu1, mu2 = lanes["mass_ratio_1"], lanes["mass_ratio_2"]
    xm = 2.0 * lanes["xi_mesh"]
    w1, w2 = supports[0] * lanes["support_w1_sq"], supports[1] * lanes["support_w2_sq"]
    c1, c2 = lanes["support_c1"], lanes["support_c2"]
    k = np.broadcast_to(k, mu1.shape)
    zero = np.zeros_like(mu1)
    total = 1.0 + mu1 + mu2
    C = np.array([[total * xm, c1, -c2], [mu1 * xm, c1, zero], [-mu2 * xm, zero, c2]])
    K = np.array([[total * k, w1, -w2], [mu1 * k, w1, zero], [-mu2 * k, zero, w2]])
    return np.moveaxis(C, -1, 0), np.moveaxis(K, -1, 0)


_LINEAR_GROUPS = ("mass_ratio_1", "mass_ratio_2", "xi_mesh", "support_w1_sq", "support_w2_sq", "support_c1",
                  "support_c2")


def fastest_rate(lanes):
    """Largest ``|lambda|`` (per unit tau) of the linearised system per lane, over every contact
    state (mesh and each bearing in contact or inside its clearance; damping acts in all of them)
    and both ends of the stiffness range ``1 -+ sum(kappa)``."""
    # the eigenvalues depend on a few groups only, shared by most lanes (e.g. all frequencies)
    table = np.stack([lanes[g] for g in _LINEAR_GROUPS] + [lanes["kappa"].sum(axis=0)])
    first, where = distinct_lanes(table)
    distinct = table[:, first]
    groups = dict(zip(_LINEAR_GROUPS, distinct))
    rate = np.zeros(first.size)
    for k in (0.0, 1.0 - distinct[-1], 1.0 + distinct[-1]):
        for supports in ((1.0, 1.0), (1.0, 0.0), (0.0, 1.0), (0.0, 0.0)):
            C, K = linear_matrices(groups, k, supports)
            A = np.zeros((C.shape[0], 6, 6))
            A[:, :3, 3:] = np.eye(3)
            A[:, 3:, :3] = -K
            A[:, 3:, 3:] = -C
            rate = np.maximum(rate, np.abs(np.linalg.eigvals(A)).max(axis=1))
    return rate[where]


def switching_phases(lanes):
    return np.empty((0, lanes["Omega"].size))


def tables(lanes, stages, start, end):
    return {"stiffness": lanes_fourier_stiffness(lanes, stages),
            "force": (transmission_error_force(lanes, stages)
                      + lanes["f_a"] * np.cos(2.0 * np.pi * stages + lanes["phi_a"])),
            "backlash": time_varying_backlash(lanes["b"], lanes["backlash_alpha"], stages)}


def constants(lanes):
    return {row: lanes[row] for row in P._fields}


OUTPUTS = (
    Output("mesh_force", "dynamic mesh force k(tau) f(Y, B(tau)) + 2 xi_m Y' over b_c m_e omega_n^2 = k_m b_c"),
    Output("bearing_force_1", "support force of the driving gear w_1^2 f(Y_1, B_1) + c_1 Y_1' over b_c m_1 omega_n^2"),
    Output("bearing_force_2", "support force of the driven gear w_2^2 f(Y_2, B_2) + c_2 Y_2' over b_c m_2 omega_n^2"),
    Output("mesh_contact", "mesh contact state: 1 drive side (Y > B), 0 separated, -1 back side (Y < -B)"),
    Output("bearing_contact_1", "bearing contact state of the driving gear: 1 (Y_1 > B_1), 0 free, -1 (Y_1 < -B_1)"),
    Output("bearing_contact_2", "bearing contact state of the driven gear: 1 (Y_2 > B_2), 0 free, -1 (Y_2 < -B_2)"),
)


#: the gear mesh and the two bearings; their static forces are the means of the forces over a
#: periodic steady state, where every acceleration averages to zero: f_m, f_1 - mu_1 f_m, f_2 + mu_2 f_m
CONTACTS = (
    Contact("mesh", "gear mesh", displacement="Y", clearance="backlash", force="mesh_force",
            static_force=lambda lanes: lanes["f_m"]),
    Contact("bearing_1", "bearing of the driving gear", displacement="Y1", clearance="b1", force="bearing_force_1",
            static_force=lambda lanes: lanes["f1"] - lanes["mass_ratio_1"] * lanes["f_m"]),
    Contact("bearing_2", "bearing of the driven gear", displacement="Y2", clearance="b2", force="bearing_force_2",
            static_force=lambda lanes: lanes["f2"] + lanes["mass_ratio_2"] * lanes["f_m"]),
)


def output_values(lanes, y, phase):
    x, v, x1, v1, x2, v2 = y
    c = coefficients_at(tables, lanes, phase)
    values = {"mesh_force": c["stiffness"] * backlash_function(x, c["backlash"]) + 2.0 * lanes["xi_mesh"] * v,
              "mesh_contact": contact_state(x, c["backlash"])}
    for i, (position, velocity) in ((1, (x1, v1)), (2, (x2, v2))):
        clearance = lanes[f"b{i}"]
        values[f"bearing_force_{i}"] = (lanes[f"support_w{i}_sq"] * backlash_function(position, clearance)
                                        + lanes[f"support_c{i}"] * velocity)
        values[f"bearing_contact_{i}"] = contact_state(position, clearance)
    return values


MODEL = Model(
    name="multi_clearance",
    description="3-DOF spur pair: gear backlash, two bearing clearances, time-varying mesh stiffness",
    source="seed 003 sec. 2, eqs. (9)-(17), Table 1",
    states=(State("Y", "dimensionless relative mesh displacement"),
            State("dY", "dimensionless relative mesh velocity"),
            State("Y1", "dimensionless bearing displacement of the driving gear"),
            State("dY1", "dimensionless bearing velocity of the driving gear"),
            State("Y2", "dimensionless bearing displacement of the driven gear"),
            State("dY2", "dimensionless bearing velocity of the driven gear")),
    params=PARAMS,
    rhs=rhs,
    constant_rows=P,
    constants=constants,
    table_rows=C,
    tables=tables,
    switching_phases=switching_phases,
    cross_check=check_fourier_harmonics,
    derive=derive,
    fastest_rate=fastest_rate,
    outputs=OUTPUTS,
    output_values=output_values,
    jacobian=jacobian,
    switching=switching,
    second_order=((0, 1), (2, 3), (4, 5)),
    quantity_rows=Q,
    quantities=quantities,
    contacts=CONTACTS,
)
