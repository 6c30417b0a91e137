"""Seed 001's internal spur pair: five meshing states, a dissipative contact force and EHL friction.

An external pinion drives an internal ring. With ``x`` the dynamic transmission error along the line
of action over the length scale ``b_c`` and ``D(tau) = b (1 + alpha sin(Omega tau))`` the half
backlash, the dimensionless equation (seed 001's, with its meshing state function ``h`` written out):

    x'' + h(tau, x) [F_e(delta, tau) (1 + chi phi(delta' / u)) + 2 xi x'] = F + eps Omega^2 cos(Omega tau)

* drive side (``x > D``): ``delta = x - D``, ``h = 1 + h_d(tau)``;
* back side (``x < -D``): ``delta = -x - D``, the force acts the other way, ``h = 1 + h_b(tau)``;
* apart (``|x| <= D``): ``h = 0``, no force (seed 001's damping acts in contact only).

``F_e``, the elastic force of a penetration, sums over the tooth pairs in contact on that side each
pair's series combination of its teeth (bending, shear, axial compression and foundation, the
potential-energy compliance of the pinion and the ring tooth) with the contact law (Pereira,
Ramalho and Ambrosio's cylinder law, in place of the potential-energy Hertz term; with
``contact_law=linear``, the Hertz term itself). ``1 + chi phi(delta'/u)``, ``chi = 3 (1 - c_e^2)/4``,
is the Lankarani-Nikravesh hysteresis of seed 001's force (``phi(z) = z`` where every impact stays,
saturated beyond: RATE_CEILING), with ``u`` the penetration rate when the contact began: a memory
state set at every crossing into contact. ``h_d``, ``h_b``: the friction
moments of the EHL (Xu-Kahraman) coefficient of every pair in contact, at the nominal load ``F``,
shared as the pairs' stiffnesses share it (seed 000's form). The double and single contact zones
of each side come from its own flanks' mesh phase, so the five states are the side in contact
times the number of its pairs in contact, and disengagement.

States ``(x, v = x', w)``, ``w`` the memory of the approach velocity ``u = sqrt(w^2 + U_FLOOR^2)``.
Equations, choices and parameter table: docs/models.md, "internal_multistate".
"""

from __future__ import annotations

import math
from dataclasses import replace

import numba
import numpy as np

from gearmodels.gear import (GEOMETRY_PARAMS, TEMPERATURE_PARAMS, THERMAL_PARAMS, backlash_closure, check_geometry,
                             check_temperature, drive_flash, flash_coefficient, gear_groups, inside_steps, operating_point,
                             pair_of, stiffness_factor, PAIR, GEOMETRY)
from gearmodels.models.base import (Choice, Contact, Model, Output, ParameterError, ParamSet, Section, State,
                                    coefficients_at, oscillator_rate, rows, scalar)
from gearmodels.physics import contact_law
from gearmodels.physics.backlash import BACKLASH_ALPHA, clearance_surfaces, time_varying_backlash
from gearmodels.physics.friction import (GEAR_OIL_VISCOSITY, GROUND_FLANK_ROUGHNESS, back_contact_positions,
                                         friction_term, xu_kahraman_mesh_mu)
from gearmodels.physics.mesh_stiffness import hertz_stiffness, tooth_compliance

P = rows("xi", "chi", "saturation_below", "law_stiffness", "law_exponent")
# per side (drive, back): each pair's tooth stiffness (0 out of contact), the friction term, whether
# one pair alone carries the side's load; the excitation, the half backlash and its rate, the
# drive-side flash coefficient
C = rows("drive_1", "drive_2", "back_1", "back_2", "drive_friction", "back_friction", "drive_single", "back_single",
         "force", "backlash", "backlash_rate", "flash")
Q = rows("mesh_force", "flash_temperature", "single_drive_gap", "double_drive_gap", "single_back_gap",
         "double_back_gap")

#: the approach velocity the hysteresis divides by is held above this (a grazing contact would
#: otherwise damp without bound): 0.02 b_c omega_n, 34 mm/s for seed 001's pair
U_FLOOR = 0.02
#: the hysteresis factor is Lankarani and Nikravesh's ``1 + chi z`` of the penetration rate ``z`` in
#: approach velocities up to ``RATE_CEILING - 1`` (an impact has z in [-e, 1]; a grazing contact that
#: the load drives in faster has more), then saturates smoothly (C1) to ``1 + RATE_CEILING chi``, so
#: that the damping it adds stays bounded; below ``z = -1`` it saturates to 0 at the most, so that
#: it never pulls the flanks together
RATE_CEILING = 10.0
#: the drop from a zone's state into "not this section" of a zone-split gap: any negative number
_OFF = -1.0


@numba.njit(cache=True, nogil=True)
def _elastic(depth, tooth_1, tooth_2, p):
    """The elastic force of a penetration ``depth`` on one side and its derivative: the side's
    pairs in contact, each its teeth in series with the contact law (none where ``depth <= 0``)."""
    force = stiffness = 0.0
    if depth > 0.0:
        for tooth in (tooth_1, tooth_2):
            if tooth > 0.0:
                pair_force, pair_stiffness = contact_law.series_force(depth, tooth, p[P.law_stiffness],
                                                                      p[P.law_exponent])
                force += pair_force
                stiffness += pair_stiffness
    return force, stiffness


@numba.njit(cache=True, nogil=True, inline="always")
def _saturated(z, below):
    """``phi(z)`` and ``phi'(z)``: ``z`` on [-1, RATE_CEILING - 1]; above, a quadratic over a width 2
    to RATE_CEILING; below, one over a width ``below`` to ``-1 - below / 2``."""
    if z > RATE_CEILING - 1.0:
        t = min(z - (RATE_CEILING - 1.0), 2.0)
        return RATE_CEILING - 1.0 + t - 0.25 * t * t, 1.0 - 0.5 * t
    if z < -1.0:
        t = min(-1.0 - z, below)
        return -1.0 - t + 0.5 * t * t / below, 1.0 - t / below
    return z, 1.0


@numba.njit(cache=True, nogil=True)
def _side(sign, y, p, c, tooth_1, tooth_2):
    """One side's mesh force (``sign`` +1: drive, -1: back; 0 where it is apart) and its derivatives
    in ``x``, ``v`` and ``w``. The side's penetration is ``sign x - D``, its rate ``sign v - D'``;
    the hysteresis factor is ``1 + chi phi(rate / a)`` (:func:`_saturated`), ``a = sqrt(w^2 +
    U_FLOOR^2)`` the approach velocity the memory state ``w`` keeps (smooth in ``w``, held above
    U_FLOOR)."""
    depth = sign * y[0] - c[C.backlash]
    if depth <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    elastic, stiffness = _elastic(depth, tooth_1, tooth_2, p)
    approach = math.sqrt(y[2] * y[2] + U_FLOOR * U_FLOOR)
    z = (sign * y[1] - c[C.backlash_rate]) / approach
    phi, slope = _saturated(z, p[P.saturation_below])
    factor = 1.0 + p[P.chi] * phi
    by_rate = p[P.chi] * slope / approach
    # dz/dw = -z / a * da/dw, da/dw = w / a
    by_memory = -p[P.chi] * slope * z * y[2] / (approach * approach)
    damping = 2.0 * p[P.xi]
    return (sign * elastic * factor + damping * y[1], stiffness * factor, elastic * by_rate + damping,
            sign * elastic * by_memory)


# the model's functions are called by the kernels, not inlined into them: a step is the series
# solve's anyway, and inlined copies at every call site of the RK4, crossing and records bodies
# tripled the kernels' compile time
@numba.njit(cache=True, nogil=True)
def rhs(y, p, c):
    drive = _side(1.0, y, p, c, c[C.drive_1], c[C.drive_2])[0]
    back = _side(-1.0, y, p, c, c[C.back_1], c[C.back_2])[0]
    return y[1], c[C.force] - (1.0 + c[C.drive_friction]) * drive - (1.0 + c[C.back_friction]) * back, 0.0


@numba.njit(cache=True, nogil=True)
def jacobian(y, p, c):
    _, dx_d, dv_d, du_d = _side(1.0, y, p, c, c[C.drive_1], c[C.drive_2])
    _, dx_b, dv_b, du_b = _side(-1.0, y, p, c, c[C.back_1], c[C.back_2])
    h_d, h_b = 1.0 + c[C.drive_friction], 1.0 + c[C.back_friction]
    return (0.0, 1.0, 0.0,
            -h_d * dx_d - h_b * dx_b, -h_d * dv_d - h_b * dv_b, -h_d * du_d - h_b * du_b,
            0.0, 0.0, 0.0)


@numba.njit(cache=True, nogil=True)
def switching(y, p, c):
    return clearance_surfaces(y[0], c[C.backlash])


@numba.njit(cache=True, nogil=True)
def memory(y, p, c, k, rising):
    # contact begins where x - D rises through 0 (drive side) or x + D falls through 0 (back side):
    # w keeps the penetration rate there, the approach velocity, as sqrt(rate^2 - U_FLOOR^2) (0
    # below the floor), so that _side's a is the rate itself or the floor
    x, v, w = y
    if (k == 0 and rising) or (k == 1 and not rising):
        rate = (v if k == 0 else -v) - c[C.backlash_rate]
        return x, v, math.sqrt(max(rate * rate - U_FLOOR * U_FLOOR, 0.0))
    return x, v, w


@numba.njit(cache=True, nogil=True)
def quantities(y, p, c):
    force = _side(1.0, y, p, c, c[C.drive_1], c[C.drive_2])[0] + _side(-1.0, y, p, c, c[C.back_1], c[C.back_2])[0]
    x = y[0]
    drive, back = x - c[C.backlash], -x - c[C.backlash]
    single_drive, single_back = c[C.drive_single] > 0.5, c[C.back_single] > 0.5
    # a contact's gap inside its zone, a negative constant outside it: the zone's switch falls on a
    # step node, so only a crossing inside a step, a contact beginning (an impact), counts as an onset
    return (force, drive_flash(c[C.flash], force),
            drive if single_drive else _OFF, _OFF if single_drive else drive,
            back if single_back else _OFF, _OFF if single_back else back)


GEAR_DEFAULTS = {"teeth_pinion": 21, "teeth_gear": 84, "module": 5e-3, "pressure_angle": math.degrees(0.35),
                 "face_width": 50e-3, "internal_gear": 1, "youngs_modulus": 210e9, "poisson_ratio": 0.3,
                 # steel discs: the pinion solid to its pitch circle, the ring a rim from its root circle
                 # to 240 mm (docs/models.md)
                 "inertia_pinion": 4.7e-3, "inertia_gear": 0.70, "backlash_scale": 5e-5}


def _with_defaults(params, defaults):
    return tuple(replace(p, default=defaults[p.name]) if p.name in defaults else p for p in params)


PARAMS = ParamSet((
    scalar("xi", 0.05, "mesh damping ratio, acting in contact only", lower=0.0, symbol=r"$\xi$"),
    scalar("Omega", 1.0, "dimensionless meshing frequency", lower=0.0, lower_open=True, symbol=r"$\omega$"),
    scalar("f_m", 0.16, "dimensionless load F", lower=0.0, symbol=r"$F$"),
    scalar("f_h", 0.23, "dimensionless error amplitude eps", lower=0.0, symbol=r"$\varepsilon$"),
    scalar("b", 1.0, "dimensionless nominal half backlash D0", lower=0.0, lower_open=True, symbol=r"$D_0$"),
    replace(BACKLASH_ALPHA, default=0.1),
    scalar("restitution", 0.8, "coefficient of restitution c_e of the contact law's hysteresis", lower=0.0,
           lower_open=True, upper=1.0, symbol=r"$c_e$"),
    Choice("contact_law", "pereira", ("pereira", "linear"),
           "contact law in series with the teeth (linear: the potential-energy Hertz term)"),
    Choice("friction", "ehl", ("ehl", "none"), "tooth friction (ehl: Xu-Kahraman)"),
    scalar("viscosity", GEAR_OIL_VISCOSITY, "dynamic viscosity of the oil at the inlet temperature", "Pa s",
           lower=1e-4, upper=1.0),
    scalar("roughness", GROUND_FLANK_ROUGHNESS, "composite RMS roughness of the flanks", "m", lower=0.0, upper=5e-6),
    *_with_defaults(GEOMETRY_PARAMS, GEAR_DEFAULTS),
    *_with_defaults(THERMAL_PARAMS, GEAR_DEFAULTS),
    *TEMPERATURE_PARAMS,
))


def cross_check(lanes):
    check_geometry(lanes, internal=True)
    check_temperature(lanes)
    missing = lanes["backlash_scale"] <= 0.0
    if np.any(missing):
        raise ParameterError("backlash_scale = 0 is not allowed: this model's contact law and friction are "
                             "dimensional: allowed a length scale b_c > 0 (gear=seed001)", "backlash_scale")
    try:
        contact_law.check_restitution(lanes["restitution"])
    except ValueError as exc:
        raise ParameterError(str(exc), "restitution") from None
    pereira = lanes["contact_law"] == "pereira"
    if pereira.any():
        # the law's clearance is the nominal backlash b_c D0 (docs/models.md, "Contact law")
        try:
            contact_law.check_clearance(law_clearance(lanes)[pereira], "b x backlash_scale")
        except ValueError as exc:
            raise ParameterError(str(exc)) from None


def law_clearance(lanes) -> np.ndarray:
    """The clearance ``dR`` (m) of Pereira et al.'s law (per lane, or of one geometry group): the nominal
    half backlash ``b_c D0``."""
    return lanes["b"] * lanes["backlash_scale"]


def pair_tooth_stiffness(pair, contact, E, nu):
    """Each pair's stiffness of its two teeth alone (bending, shear, axial, foundation; N/m) at the
    contacts ``contact`` (a ``ContactState``, either flank), 0 out of contact: ``(n_pairs, ...)``."""
    width = min(pair.pinion.face_width, pair.gear.face_width)
    # out of contact the radii are NaN, and so is the compliance the selection drops
    compliance = (tooth_compliance(pair.pinion, contact.contact_radius_pinion, E, nu, width).total
                  + tooth_compliance(pair.gear, contact.contact_radius_gear, E, nu, width).total)
    return np.where(contact.in_contact, 1.0 / compliance, 0.0)


def constants(lanes):
    stiffness, exponent = np.empty(lanes["Omega"].size), np.ones(lanes["Omega"].size)
    for g, index in gear_groups(lanes, GEOMETRY + ("backlash_scale", "b")):
        pair, k_mean, _ = operating_point(g)
        width = min(pair.pinion.face_width, pair.gear.face_width)
        E, nu = g["youngs_modulus"], g["poisson_ratio"]
        linear = lanes["contact_law"][index] == "linear"
        stiffness[index[linear]] = hertz_stiffness(E, nu, width) / k_mean
        if (~linear).any():
            kappa, n = contact_law.dimensionless_contact_constants(law_clearance(g), width, E, nu,
                                                                   g["backlash_scale"], k_mean)
            stiffness[index[~linear]], exponent[index[~linear]] = kappa, n
    chi = contact_law.lankarani_nikravesh_chi(lanes["restitution"])
    # the saturation below z = -1 ends where the factor reaches 0 at the most: 1 - chi (1 + s/2) >= 0
    below = np.minimum(1.0, 2.0 * (1.0 / np.maximum(chi, 1e-300) - 1.0))
    return {"xi": lanes["xi"], "chi": chi, "saturation_below": below,
            "law_stiffness": stiffness * stiffness_factor(lanes), "law_exponent": exponent}


def _pair_shares(teeth, hertz):
    """Each pair's share of a side's load as the potential-energy pair stiffnesses (teeth in series
    with the Hertz term) share it: ``(n_pairs, ...)``."""
    pairs = np.where(teeth > 0.0, 1.0 / (1.0 / np.where(teeth > 0.0, teeth, 1.0) + 1.0 / hertz), 0.0)
    total = pairs.sum(axis=0)
    return pairs / np.where(total > 0.0, total, 1.0)


def pinion_back_travel(g: dict) -> float:
    """How far (m, along the line of action) the back flanks' contacts sit from the zero-backlash
    mesh's, ``SpurPair.back_phase_offset``'s argument: the ring's share of the total normal backlash
    ``2 b_c D0``, half of it (each member's teeth thinned by half the backlash: docs/models.md)."""
    return g["b"] * g["backlash_scale"]


def side_coefficients(g: dict, pair, phase: np.ndarray, side: str, pinion_speed: np.ndarray, normal_load: np.ndarray,
                      lanes_friction: np.ndarray, viscosity: np.ndarray, roughness: np.ndarray):
    """One side's coefficients at the drive-side mesh phases ``phase`` (cycles, ``(n,)``): each pair's
    tooth stiffness (N/m, ``(2, n)``), whether one pair alone is in contact (``(n,)``) and the friction
    term h (``(n, L)`` for the lanes' pinion speeds, nominal normal loads (N), oil viscosities and
    roughnesses, 0 where ``lanes_friction`` is off)."""
    E, nu = g["youngs_modulus"], g["poisson_ratio"]
    own = phase if side == "drive" else pair.back_phase(phase, pinion_back_travel(g))
    contact = pair.contact_positions(own) if side == "drive" else back_contact_positions(pair, own)
    teeth = pair_tooth_stiffness(pair, contact, E, nu)
    single = (teeth > 0.0).sum(axis=0) == 1
    h = np.zeros((phase.size, pinion_speed.size))
    if lanes_friction.any():
        width = min(pair.pinion.face_width, pair.gear.face_width)
        share = np.repeat(_pair_shares(teeth, hertz_stiffness(E, nu, width))[:, :, None], lanes_friction.sum(), axis=2)
        grid = np.repeat(own[:, None], lanes_friction.sum(), axis=1)
        speed = pinion_speed[lanes_friction]
        mu = xu_kahraman_mesh_mu(pair, grid, speed, normal_load[lanes_friction], E, nu, E, nu, viscosity[lanes_friction],
                                 roughness[lanes_friction], load_share=share, side=side)
        h[:, lanes_friction] = friction_term(pair, grid, speed, share, np.nan_to_num(mu),
                                             (g["inertia_pinion"], g["inertia_gear"]), side)
    return teeth, single, h


def tables(lanes, stages, start, end):
    n_steps = stages.shape[0]
    out = {row: np.zeros(stages.shape) for row in ("drive_1", "drive_2", "back_1", "back_2", "drive_friction",
                                                  "back_friction", "drive_single", "back_single")}
    # each step sees its own side of a jump: stage phases at the nodes are read just inside the step
    inside = inside_steps(stages, start, end)
    for g, index in gear_groups(lanes, GEOMETRY + ("backlash_scale", "b")):
        pair, k_mean, omega_n = operating_point(g)
        # lanes with one geometry share their phases: the potential-energy integrals and the friction
        # are evaluated once per distinct phase
        distinct, where = np.unique(inside[:, :, index], return_inverse=True)
        where = where.reshape(n_steps, 3, index.size)
        speed = lanes["Omega"][index] * omega_n / g["teeth_pinion"]
        load = lanes["f_m"][index] * k_mean * g["backlash_scale"]
        on = lanes["friction"][index] == "ehl"
        for side in ("drive", "back"):
            teeth, single, h = side_coefficients(g, pair, distinct, side, speed, load, on, lanes["viscosity"][index],
                                                 lanes["roughness"][index])
            out[f"{side}_1"][:, :, index] = teeth[0][where] / k_mean
            out[f"{side}_2"][:, :, index] = teeth[1][where] / k_mean
            out[f"{side}_single"][:, :, index] = single[where]
            out[f"{side}_friction"][:, :, index] = np.take_along_axis(
                h, where.reshape(-1, index.size), axis=0).reshape(n_steps, 3, index.size)
    factor = stiffness_factor(lanes)
    for row in ("drive_1", "drive_2", "back_1", "back_2"):
        out[row] *= factor
    omega, b = lanes["Omega"], np.maximum(lanes["b"] - backlash_closure(lanes), 0.0)
    angle = 2.0 * np.pi * stages
    out.update(force=lanes["f_m"] + lanes["f_h"] * omega**2 * np.cos(angle),
               backlash=time_varying_backlash(b, lanes["backlash_alpha"], stages),
               backlash_rate=b * lanes["backlash_alpha"] * omega * np.cos(angle),
               flash=flash_coefficient(lanes, inside))
    return out


def switching_phases(lanes):
    """Where each side's number of pairs in contact changes and where its pairs pass the pitch
    point (the friction reverses), as drive-side mesh phases."""
    phases = np.full((6, lanes["Omega"].size), np.nan)
    for g, index in gear_groups(lanes, PAIR + ("b", "backlash_scale")):
        phases[:, index] = pair_switches(g)[:, None]
    return phases


def pair_switches(g: dict) -> np.ndarray:
    """The six switching phases of :func:`switching_phases` of one geometry group."""
    pair, travel = pair_of(g), pinion_back_travel(g)
    return np.concatenate([pair.zone_boundaries, pair.back_zone_boundaries(travel),
                           [pair.pitch_phase, pair.back_pitch_phase(travel)]])


#: uniform phases (per cycle) at which :func:`fastest_rate` samples the stiffness and friction, besides
#: both sides of every switch (both are smooth in between), and the margin that covers the sampling
_RATE_PHASES, _RATE_MARGIN = 256, 1e-3
#: the penetration (in b_c) up to which the step check bounds the hysteresis's damping, which grows
#: with the elastic force: 3 b_c, twenty times seed 001's static deflection (docs/models.md)
_PENETRATION_BOUND = 3.0


def fastest_rate(lanes):
    """Largest ``|lambda|`` over the cycle and both sides: the teeth's stiffness (the series law is
    never stiffer) times the friction factor and the hysteresis's ceiling ``1 + RATE_CEILING chi``, with
    the viscous damping and the hysteresis's ``chi F / u`` at ``u = U_FLOOR`` and the teeth's force at
    :data:`_PENETRATION_BOUND`."""
    rate = np.empty(lanes["Omega"].size)
    chi = contact_law.lankarani_nikravesh_chi(lanes["restitution"])
    for g, index in gear_groups(lanes, GEOMETRY + ("backlash_scale", "b")):
        pair, k_mean, omega_n = operating_point(g)
        switches = pair_switches(g)
        phase = np.concatenate([np.arange(_RATE_PHASES) / _RATE_PHASES, np.mod(switches - 1e-10, 1.0),
                                np.mod(switches + 1e-10, 1.0)])
        speed = lanes["Omega"][index] * omega_n / g["teeth_pinion"]
        load = lanes["f_m"][index] * k_mean * g["backlash_scale"]
        on = lanes["friction"][index] == "ehl"
        worst = np.zeros(index.size)
        for side in ("drive", "back"):
            teeth, _, h = side_coefficients(g, pair, phase, side, speed, load, on, lanes["viscosity"][index],
                                             lanes["roughness"][index])
            scale = 1.0 + h  # (n, L)
            teeth_stiffness = (teeth.sum(axis=0)[:, None] / k_mean) * stiffness_factor(lanes)[index]
            stiffness = scale * teeth_stiffness * (1.0 + RATE_CEILING * chi[index])
            force = teeth_stiffness * _PENETRATION_BOUND
            damping = scale * (2.0 * lanes["xi"][index] + chi[index] * force / U_FLOOR)
            worst = np.maximum(worst, np.maximum(oscillator_rate(stiffness, damping), damping).max(axis=0))
        rate[index] = worst
    return rate * (1.0 + _RATE_MARGIN)


@numba.njit(cache=True, nogil=True)
def _side_forces(y, p, c):
    """Each side's mesh force (:func:`_side`) at every sample: states ``(3, n)``, constants
    ``(len(P), n)``, tables ``(len(C), n)``; ``(2, n)``, drive then back."""
    forces = np.empty((2, y.shape[1]))
    for i in range(y.shape[1]):
        state, constants, tables = (y[0, i], y[1, i], y[2, i]), p[:, i], c[:, i]
        forces[0, i] = _side(1.0, state, constants, tables, tables[C.drive_1], tables[C.drive_2])[0]
        forces[1, i] = _side(-1.0, state, constants, tables, tables[C.back_1], tables[C.back_2])[0]
    return forces


#: meshing state codes of the mesh_state output
MESHING_STATES = {0: "disengaged", 1: "double-tooth drive side", 2: "single-tooth drive side",
                  3: "double-tooth back side", 4: "single-tooth back side"}

OUTPUTS = (
    Output("mesh_force", "dynamic mesh force (normal, over K_av b_c): positive drive side, negative back side"),
    Output("dynamic_load_factor", "dynamic load factor: mesh force / F (NaN where F = 0)"),
    Output("mesh_contact", "mesh contact state: 1 drive side (x > D), 0 separated, -1 back side (x < -D)"),
    Output("meshing_state", "meshing state: " + ", ".join(f"{k} {v}" for k, v in MESHING_STATES.items())),
    Output("friction_term", "friction term h of the side in contact (0 separated)"),
)


def output_values(lanes, y, phase):
    x = y[0]
    c = coefficients_at(tables, lanes, phase)
    p = constants(lanes)
    flat = lambda rows, values: np.stack([np.broadcast_to(values[name], x.shape).ravel() for name in rows._fields])
    drive, back = _side_forces(np.stack([np.broadcast_to(v, x.shape).ravel() for v in y]), flat(P, p), flat(C, c))
    drive, back = drive.reshape(x.shape), back.reshape(x.shape)
    on_drive, on_back = x - c["backlash"] > 0.0, -x - c["backlash"] > 0.0
    force = drive + back
    state = np.where(on_drive, np.where(c["drive_single"] > 0.5, 2, 1),
                     np.where(on_back, np.where(c["back_single"] > 0.5, 4, 3), 0))
    return {"mesh_force": force,
            "dynamic_load_factor": force / np.where(lanes["f_m"] > 0.0, lanes["f_m"], np.nan),
            "mesh_contact": on_drive.astype(float) - on_back.astype(float),
            "meshing_state": state.astype(float),
            "friction_term": np.where(on_drive, c["drive_friction"], np.where(on_back, c["back_friction"], 0.0))}


#: the gear mesh: its static force is the load F, the mean of the mesh force's h-weighted sum over a
#: periodic steady state
MESH = Contact("mesh", "gear mesh", displacement="x", clearance="backlash", force="mesh_force",
               static_force=lambda lanes: lanes["f_m"], flash="flash_temperature")

#: seed 001's four event sections: a contact that begins inside each zone of each side
SECTIONS = (Section("p", "single_drive_gap", "single-tooth drive-side impact"),
            Section("q", "single_back_gap", "single-tooth back-side impact"),
            Section("r", "double_drive_gap", "double-tooth drive-side impact"),
            Section("s", "double_back_gap", "double-tooth back-side impact"))


MODEL = Model(
    name="internal_multistate",
    description="internal spur pair with five meshing states, a dissipative contact law and EHL friction (seed 001)",
    source="seed 001 (001_6bafedfd224fa3fa.txt): its meshing force, five states, Table 1 and Table 2",
    states=(State("x", "dimensionless dynamic transmission error X / b_c"),
            State("v", "dimensionless dynamic transmission error rate"),
            State("w", "approach velocity a of the current contact, as w = sqrt(a^2 - U_FLOOR^2) (a held above "
                       "U_FLOOR)", memory=True)),
    params=PARAMS,
    rhs=rhs,
    jacobian=jacobian,
    constant_rows=P,
    constants=constants,
    table_rows=C,
    tables=tables,
    switching_phases=switching_phases,
    fastest_rate=fastest_rate,
    cross_check=cross_check,
    outputs=OUTPUTS,
    output_values=output_values,
    switching=switching,
    memory=memory,
    second_order=((0, 1),),
    field_jumps=True,
    quantity_rows=Q,
    quantities=quantities,
    records=tuple(record for section in SECTIONS for record in section.records()),
    contacts=(MESH,),
    sections=SECTIONS,
)
