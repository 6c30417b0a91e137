"""Seed 001's internal multi-state model: its linear limit, its impacts, its sections, its refusals.

Two checks run the model's own kernel on coefficient tables replaced by known ones (the rest of the
model, its states, memory reset, series contact law, meshing states and records, unchanged): with
the tables of ``sdof_contact_damping`` and no hysteresis it must reproduce that model, and with a
constant stiffness and no load an isolated impact must rebound with the restitution the
Lankarani-Nikravesh factor gives in closed form.
"""

from dataclasses import replace

import numpy as np
import pytest

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.analysis.lyapunov import LyapunovSettings, lyapunov_spectrum
from gearmodels.analysis.orbits import Flow, shoot
from gearmodels.models.base import coefficients_at
from gearmodels.models import internal_multistate as im
from gearmodels.params import ParameterError
from gearmodels.physics.contact_law import effective_restitution, series_contact_force, series_potential

MODEL = get_model("internal_multistate")
SDOF = get_model("sdof_contact_damping")
SHARED = ("xi", "Omega", "f_m", "f_h", "b", "backlash_alpha")

#: the sdof_contact_damping parameters the replaced tables take (besides SHARED)
_SDOF_PARAMS: dict = {}


def _sdof_lanes(lanes):
    return SDOF.lane_arrays({**{name: lanes[name] for name in SHARED}, **_SDOF_PARAMS})


def _sdof_tables(lanes, stages, start, end):
    """The model's tables with each side's stiffness, the load and the backlash replaced by
    sdof_contact_damping's at the same shared parameters: one pair per side whose teeth, in series
    with the linear law's constant, have the sdof stiffness."""
    out = im.tables(lanes, stages, start, end)
    sdof = SDOF.tables(_sdof_lanes(lanes), stages, start, end)
    law = im.constants(lanes)["law_stiffness"]
    k = sdof["stiffness"]
    teeth = k * law / (law - k) if np.all(lanes["contact_law"] == "linear") else k
    out.update(drive_1=teeth, back_1=teeth, drive_2=np.zeros_like(k), back_2=np.zeros_like(k),
               force=sdof["force"], backlash=sdof["backlash"])
    return out


#: the same model (same compiled kernel: same name and functions) on the replaced tables, with
#: sdof's step nodes
REPLACED = replace(MODEL, tables=_sdof_tables,
                   switching_phases=lambda lanes: SDOF.switching_phases(_sdof_lanes(lanes)))


def test_without_hysteresis_or_friction_it_is_sdof_contact_damping_on_its_tables():
    omega = np.array([0.55, 0.9, 1.3, 1.7, 2.2])
    shared = {"xi": 0.04, "Omega": omega, "f_m": 0.1, "f_h": 0.12, "b": 1.0, "backlash_alpha": 0.15}
    _SDOF_PARAMS.clear()
    # from rest, a few periods: the same arithmetic in another order differs in the last bits, and a
    # weakly stable orbit's long transient would amplify those
    settings = RK4Settings(steps_per_period=256, transient_periods=2, kept_periods=10)
    ours = integrate_lanes(REPLACED, {**shared, "restitution": 1.0, "friction": "none", "contact_law": "linear"},
                           settings, np.array([0.3, 0.0, 0.0]))
    theirs = integrate_lanes(SDOF, shared, settings, np.array([0.3, 0.0]))
    assert np.all(np.isfinite(ours.poincare))
    # both take the same impacts: the motion is not trivial
    assert np.nanmax(ours.poincare[:, :, 0]) > 1.0 and np.nanmin(ours.poincare[:, :, 0]) < 1.5
    np.testing.assert_allclose(ours.poincare[:, :, :2], theirs.poincare, rtol=0, atol=1e-9)


@pytest.mark.parametrize("law", ["pereira", "linear"])
def test_an_isolated_impact_rebounds_with_the_lankarani_nikravesh_restitution(law):
    """No load, damping, friction or backlash variation and a constant stiffness: between impacts
    the flanks fly apart at constant speed, and every impact, on either side, multiplies the speed
    by the restitution of chi = 3 (1 - c_e^2) / 4 whatever the elastic law, since the hysteresis
    scales the elastic force by a function of the velocity alone (contact_law.effective_restitution)."""
    _SDOF_PARAMS.clear()
    _SDOF_PARAMS.update(kappa=(0.0,))
    # c_e = 1: no hysteresis, the impact conserves the energy
    restitution = np.array([0.3, 0.5, 0.8, 0.95, 1.0])
    params = {"xi": 0.0, "Omega": 0.05, "f_m": 0.0, "f_h": 0.0, "b": 1.0, "backlash_alpha": 0.0,
              "restitution": restitution, "friction": "none", "contact_law": law}
    settings = RK4Settings(steps_per_period=8192, transient_periods=0, kept_periods=1, max_local_maxima=8)
    speed = 0.5
    response = integrate_lanes(REPLACED, params, settings, np.array([0.95, speed, speed]))
    times = np.concatenate([response.records[s.times][:, 0] for s in im.SECTIONS], axis=1)
    rates = np.concatenate([response.records[s.rates][:, 0] for s in im.SECTIONS], axis=1)
    order = np.argsort(np.where(np.isnan(times), np.inf, times), axis=1)
    rates = np.take_along_axis(rates, order, axis=1)[:, :3]
    expected = effective_restitution(restitution)
    # the Hermite slope of a step whose end is already in contact: O(h^2) of the deceleration
    np.testing.assert_allclose(rates[:, 0], speed, rtol=2e-5)
    np.testing.assert_allclose(rates[:, 1] / rates[:, 0], expected, rtol=1e-4)
    np.testing.assert_allclose(rates[:, 2] / rates[:, 1], expected, rtol=1e-4)


@pytest.mark.parametrize("override, key", [
    ({"internal_gear": 0}, "internal_gear"),
    ({"backlash_scale": 0.0}, "backlash_scale"),
    ({"restitution": 0.0}, "restitution"),
    ({"backlash_scale": 1e-8}, "b x backlash_scale"),
])
def test_bad_input_is_refused_in_one_line_naming_the_setting(override, key):
    with pytest.raises(ParameterError) as error:
        MODEL.lane_arrays({"Omega": np.array([1.0]), **override})
    message = str(error.value)
    assert key in message and "allowed" in message and "\n" not in message


def test_section_crossings_converge_to_the_event_located_periodic_orbit():
    """At omega = 2 shooting on the event-located flow finds a stable period-1 orbit (|mu| = 0.82)
    with one drive-side impact per period, in the double-tooth zone (Sigma_r). The lane kernel's
    crossing time and impact velocity there converge to the flow's: first order in the step, as the
    damping's jump at contact makes the fixed-step kernel; at 512 steps within 1.2e-5 of a period
    and 2.9e-5 in velocity (measured)."""
    omega = 2.0
    orbit = shoot(Flow(MODEL, {"Omega": omega}, steps_per_period=2048), np.array([0.83, 0.0, 0.58]))
    assert orbit.multipliers.size == 3 and np.abs(orbit.multipliers).max() < 0.9
    onsets = [e for e in orbit.events if e.surfaces == (0,) and e.state[1] > 0.0]
    assert len(onsets) == 1
    phase = onsets[0].phase % 1.0
    lanes = MODEL.lane_arrays({"Omega": np.array([omega])})
    coefficients = coefficients_at(im.tables, lanes, np.array([[phase]]))
    assert coefficients["drive_single"][0, 0] == 0.0  # the double-tooth zone
    velocity = onsets[0].state[1] - coefficients["backlash_rate"][0, 0]
    errors = {}
    for steps in (256, 512, 4096):
        settings = RK4Settings(steps_per_period=steps, transient_periods=60, kept_periods=2, max_local_maxima=4)
        records = integrate_lanes(MODEL, {"Omega": np.array([omega])}, settings, orbit.state).records
        assert records["sigma_r_count"][0, -1] == 1 and records["sigma_p_count"][0, -1] == 0
        errors[steps] = (abs(records["sigma_r_time"][0, -1, 0] - phase),
                         abs(records["sigma_r_rate"][0, -1, 0] - velocity))
    assert errors[512][0] < 2e-5 and errors[512][1] < 4e-5
    assert errors[4096][0] < errors[256][0] / 8 and errors[4096][1] < errors[256][1] / 8


def test_lyapunov_exponents_are_the_floquet_exponents_of_a_stable_orbit_and_positive_in_the_chaotic_band():
    """The tangent lane kernel (saltation at the contact's jump, the memory state's reset, whose
    direction it annihilates) against shooting on the event-located flow at omega = 2: its two
    leading exponents are ln|mu| / T of the complex pair (-0.0615). At omega = 1.5, inside the band
    the study finds not periodic, the largest exponent is positive (0.074 measured)."""
    orbit = shoot(Flow(MODEL, {"Omega": 2.0}, steps_per_period=2048), np.array([0.83, 0.0, 0.58]))
    floquet = np.log(np.abs(orbit.multipliers[:2])) / np.pi
    spectrum = lyapunov_spectrum(MODEL, {"Omega": np.array([2.0, 1.5])},
                                 LyapunovSettings(steps_per_period=1024, transient_periods=200, averaging_periods=400),
                                 np.zeros(3)).exponents
    assert np.isfinite(spectrum[:, :2]).all()
    np.testing.assert_allclose(spectrum[0, :2], floquet, rtol=3e-2)
    assert spectrum[1, 0] > 0.03


class _SmoothTables:
    """The model's tables as Chebyshev interpolants on each interval between its switching phases
    (every row is smooth there), with the time derivatives of the teeth's stiffnesses: the tables at
    any time for an adaptive integrator, at the cost of a few hundred table evaluations."""

    DEGREE = 40

    def __init__(self, lanes, period):
        self.period = period
        self.bounds = np.unique(np.concatenate([[0.0, 1.0], np.mod(im.switching_phases(lanes)[:, 0], 1.0)]))
        nodes = np.cos(np.pi * (np.arange(self.DEGREE + 1) + 0.5) / (self.DEGREE + 1))
        self.fits = []
        for a, b in zip(self.bounds[:-1], self.bounds[1:]):
            values = coefficients_at(im.tables, lanes, (a + (b - a) * (nodes + 1.0) / 2.0)[:, None])
            coefficients = np.polynomial.chebyshev.chebfit(
                nodes, np.stack([values[row][:, 0] for row in im.C._fields], axis=1), self.DEGREE)
            rate = np.polynomial.chebyshev.chebder(coefficients) * 2.0 / ((b - a) * period)
            self.fits.append((a, b, coefficients, rate))

    def segment(self, phase):
        return min(np.searchsorted(self.bounds, phase, side="right") - 1, len(self.fits) - 1)

    def at(self, phase, segment=None):
        """The rows at ``phase`` (cycles, in [0, 1]) on ``segment``'s side, and their time derivatives."""
        a, b, coefficients, rate = self.fits[self.segment(phase) if segment is None else segment]
        u = 2.0 * (phase - a) / (b - a) - 1.0
        return (np.polynomial.chebyshev.chebval(u, coefficients),
                np.polynomial.chebyshev.chebval(u, rate))


_SIDES = ((1.0, (im.C.drive_1, im.C.drive_2), im.C.drive_friction),
          (-1.0, (im.C.back_1, im.C.back_2), im.C.back_friction))


def _mechanical_energy(y, p, c):
    """``v^2 / 2`` and the elastic energy of every pair in contact (its teeth and the contact law)."""
    energy = 0.5 * y[1] ** 2
    for sign, pairs, _ in _SIDES:
        depth = sign * y[0] - c[im.C.backlash]
        for row in pairs:
            if depth > 0.0 and c[row] > 0.0:
                energy += series_potential(depth, c[row], p[im.P.law_stiffness], p[im.P.law_exponent])[0]
    return energy


def _powers(y, p, c, rate):
    """The power of the load and the error excitation, and those the mesh takes out: viscous damping,
    hysteresis, friction; and the parametric power of the time-varying teeth and backlash
    (``sum F_pair^2 / (2 k_pair^2) dk_pair/dtau - F_e dD/dtau``), written from the equation in
    ``internal_multistate``'s docstring, independently of its ``_side``."""
    x, v, _ = y
    viscous = hysteresis = friction = parametric = 0.0
    approach = np.hypot(y[2], im.U_FLOOR)
    for sign, pairs, friction_row in _SIDES:
        depth = sign * x - c[im.C.backlash]
        if depth <= 0.0:
            continue
        elastic = 0.0
        for row in pairs:
            if c[row] > 0.0:
                force, _ = series_contact_force(depth, c[row], p[im.P.law_stiffness], p[im.P.law_exponent])
                elastic += force
                parametric += series_potential(depth, c[row], p[im.P.law_stiffness], p[im.P.law_exponent])[1] * rate[row]
        parametric -= elastic * c[im.C.backlash_rate]
        phi = im._saturated((sign * v - c[im.C.backlash_rate]) / approach, p[im.P.saturation_below])[0]
        side_force = sign * elastic * (1.0 + p[im.P.chi] * phi) + 2.0 * p[im.P.xi] * v
        viscous += 2.0 * p[im.P.xi] * v * v
        hysteresis += v * sign * elastic * p[im.P.chi] * phi
        friction += c[friction_row] * side_force * v
    return np.array([v * c[im.C.force], viscous, hysteresis, friction, parametric])


def _power_balance(omega, state, rtol=1e-11):
    """One forcing period from ``state`` by DOP853 with the contacts located as events (the memory
    reset at each onset, the step restarted at each jump of the damping) and the works of
    :func:`_powers` integrated alongside: the end state, the works (input, viscous, hysteresis,
    friction, parametric, the latter with the energy jumps where a pair enters or leaves a side in
    contact) and the change of the mechanical energy."""
    from scipy.integrate import solve_ivp

    lanes = MODEL.lane_arrays({"Omega": np.array([omega])})
    period = 2.0 * np.pi / omega
    p = np.ascontiguousarray(MODEL.kernel_constants(lanes)[:, 0])
    smooth = _SmoothTables(lanes, period)

    def field(t, z, segment):
        c, rate = smooth.at(t / period, segment)
        return np.concatenate([im.rhs(z[:3], p, c), _powers(z[:3], p, c, rate)])

    def gaps(t, z, segment):
        return np.array(im.switching(z[:3], p, smooth.at(t / period, segment)[0]))

    z = np.concatenate([state, np.zeros(5)])
    energy_start = _mechanical_energy(state, p, smooth.at(0.0, 0)[0])
    t = 0.0
    for segment, (_, end, _, _) in enumerate(smooth.fits):
        sides = np.sign(gaps(t, z, segment))
        while t < end * period:
            # each surface is watched for a crossing away from the side the state is on, so that a
            # restart on the surface does not find its own crossing again
            events = [lambda t, z, segment, k=k: sides[k] * gaps(t, z, segment)[k] for k in range(2)]
            for event in events:
                event.terminal, event.direction = True, -1.0
            solution = solve_ivp(field, (t, end * period), z, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                                 events=events, args=(segment,))
            t, z = solution.t[-1], solution.y[:, -1].copy()
            for k in (0, 1):
                if solution.t_events[k].size:
                    sides[k] = -sides[k]
                    c = smooth.at(t / period, segment)[0]
                    z[:3] = im.memory(tuple(z[:3]), p, c, k, bool(sides[k] > 0.0))
        # a pair entering or leaving a side in contact changes its stored energy at fixed
        # penetration: the teeth's stiffness does that work at once (at the period's end, as the
        # next period begins)
        after = smooth.at(end, segment + 1)[0] if segment + 1 < len(smooth.fits) else smooth.at(0.0, 0)[0]
        z[3 + 4] += _mechanical_energy(z[:3], p, after) - _mechanical_energy(z[:3], p, smooth.at(end, segment)[0])
    energy_end = _mechanical_energy(z[:3], p, smooth.at(0.0, 0)[0])
    return z[:3], z[3:], energy_end - energy_start, smooth


def _steady_state(omega):
    """The state at phase 0 on the steady period-1 orbit: by shooting on the event-located flow at
    omega = 2 (its impacts reset the memory state); at omega = 0.3, where the contact is permanent
    and the memory state never resets (its multiplier is 1, Newton's M - I singular), the lane
    kernel's after 300 periods (smooth there: fourth order, periodic to 1e-10)."""
    if omega == 2.0:
        return shoot(Flow(MODEL, {"Omega": omega}, steps_per_period=2048), np.array([0.83, 0.0, 0.58])).state
    settings = RK4Settings(steps_per_period=1024, transient_periods=300, kept_periods=1, max_local_maxima=4)
    return integrate_lanes(MODEL, {"Omega": np.array([omega])}, settings, np.zeros(3)).poincare[0, -1]


@pytest.mark.parametrize("omega", [2.0, 0.3])
def test_power_balance_over_a_steady_period_closes(omega):
    """Over a period of the steady orbit the input work equals what viscous damping, the contact
    hysteresis and friction take out less the parametric work of the time-varying teeth and
    backlash, to the adaptive integrator's tolerance (1e-11): the model's force is the derivative
    of its elastic energy, and its damping, hysteresis and friction are the ones its equation
    states. At omega = 2 (one double-tooth drive-side impact per period) the adaptive DOP853
    integration with the contacts as events and shooting on the event-located RK4 flow agree on
    the orbit; at omega = 0.3 (permanent drive-side contact) the teeth's energy jumps where a pair
    enters or leaves are most of the parametric work (measured: 0.109 of it)."""
    state = _steady_state(omega)
    end, works, energy_change, smooth = _power_balance(omega, state)
    # the interpolated tables are the model's to round-off (the friction rows to 1e-6 of their
    # 1e-3: the EHL coefficient's logarithm of the sliding speed, whose root is a segment's end,
    # the pitch point, slows the interpolants' convergence)
    lanes = MODEL.lane_arrays({"Omega": np.array([omega])})
    probe = np.array([0.137, 0.52, 0.91])
    direct = coefficients_at(im.tables, lanes, probe[:, None])
    np.testing.assert_allclose([smooth.at(s)[0] for s in probe],
                               np.stack([direct[row][:, 0] for row in im.C._fields], axis=1), rtol=1e-10, atol=2e-9)
    np.testing.assert_allclose(end, state, atol=1e-7)  # two integrators, one orbit
    supplied, viscous, hysteresis, friction, parametric = works
    residual = supplied - viscous - hysteresis - friction + parametric - energy_change
    assert viscous > 0.0 and hysteresis > 0.0
    # it closes to 1e-9 of the largest work (6e-12 measured), and every term, friction's net work
    # the smallest (8.5e-6 against the parametric 6.7e-2 at omega = 2), is far above what it leaves
    assert abs(residual) < 1e-9 * max(abs(works)) and abs(residual) < 1e-4 * min(abs(works))
    assert abs(energy_change) < 1e-8 * supplied  # and the orbit returns to its energy
