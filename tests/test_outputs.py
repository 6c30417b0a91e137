"""Model outputs (dynamic mesh force, bearing forces, friction, contact states) against exact
solutions, static balance and hand calculations, and stored by the pipeline."""

import math
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr

from gearmodels import RK4Settings, get_model, integrate_lanes, series_outputs
from gearmodels.physics.mesh_stiffness import mesh_stiffness
from gearmodels.models.friction_sdof import GEOMETRY, operating_point

SDOF, FRICTION, MULTI = get_model("sdof"), get_model("friction_sdof"), get_model("multi_clearance")
N = 256


def outputs_of(model, params, transient, kept=2, initial=None):
    """Outputs ``{name: (lane, sample)}`` and states ``(lane, sample, state)`` of every lane's series."""
    n_lanes = next(np.size(v) for k, v in params.items() if k == model.frequency)
    out = integrate_lanes(model, params, RK4Settings(steps_per_period=N, transient_periods=transient,
                                                     kept_periods=kept),
                          np.zeros(len(model.states)) if initial is None else initial,
                          series_lanes=list(range(n_lanes)))
    assert (out.status == 0).all()
    values = series_outputs(model, params, out.series, N)
    return {o.name: values[..., i] for i, o in enumerate(model.outputs)}, out.series


def test_sdof_mesh_force_in_the_linear_limit_is_the_exact_steady_force():
    """b = 0, kappa = 0: x'' + 2 xi x' + x = f_m + f_h Omega^2 cos(Omega tau + phi), so
    x = f_m + Re(X e^{i Omega tau}), X = f_h Omega^2 e^{i phi} / (1 - Omega^2 + 2 i xi Omega), and the
    mesh force x + 2 xi x' = f_m + Re((1 + 2 i xi Omega) X e^{i Omega tau}); sample j of a kept period
    lies at Omega tau = 2 pi j / N (mod 2 pi)."""
    omega = np.array([0.4, 0.95, 1.6])
    xi, f_m, f_h, phi = 0.05, 0.1, 0.1, 0.7
    params = {"Omega": omega, "xi": xi, "f_m": f_m, "f_h": f_h, "phi": phi, "b": 0.0, "kappa": (0.0,)}
    out, _ = outputs_of(SDOF, params, transient=300)
    amplitude = f_h * omega**2 * np.exp(1j * phi) / (1 - omega**2 + 2j * xi * omega)
    rotation = np.exp(2j * np.pi * np.arange(2 * N) / N)
    force = f_m + ((1 + 2j * xi * omega)[:, None] * amplitude[:, None] * rotation).real
    x = f_m + (amplitude[:, None] * rotation).real
    scale = np.abs((1 + 2j * xi * omega) * amplitude)[:, None]
    np.testing.assert_allclose(np.abs(out["mesh_force"] - force) / scale, 0.0, atol=1e-6)
    # mean and first harmonic of the stored force (two periods: DFT bin 2) against f_m and
    # |1 + 2 i xi Omega| |X| = 0.0190, 0.666, 0.165
    spectrum = np.fft.rfft(out["mesh_force"], axis=1) / (2 * N)
    np.testing.assert_allclose(spectrum[:, 0].real, f_m, rtol=1e-9)
    np.testing.assert_allclose(2 * np.abs(spectrum[:, 2]), scale[:, 0], rtol=1e-6)
    np.testing.assert_allclose(scale[:, 0], [0.01904, 0.6660, 0.1653], rtol=1e-3)
    np.testing.assert_allclose(out["dynamic_load_factor"], out["mesh_force"] / f_m, rtol=1e-15)
    # near resonance x swings through zero: with b = 0 the contact state is the sign of x
    clear = np.abs(x) > 1e-4
    assert (x < 0).any() and (x > 0).any()
    np.testing.assert_array_equal(out["mesh_contact"][clear], np.sign(x[clear]))


def test_sdof_coefficients_are_read_at_the_sample_phase_after_a_switch():
    """Rectangular wave, eps = 1.5, q = 2: k_single = 1 / (0.5 + 2 x 0.5) = 2/3, k_double = 4/3,
    double contact for s in [0, 0.5); b(s) = b (1 + alpha sin 2 pi s). At the switches s = 0 and
    s = 0.5 the value after the switch holds."""
    b, alpha = 0.8, 0.3
    lanes = SDOF.lane_arrays({"stiffness": "rectangular", "contact_ratio": 1.5, "stiffness_ratio": 2.0,
                              "b": b, "backlash_alpha": alpha, "xi": 0.05, "f_m": 0.0})
    s = np.array([0.0, 0.25, 0.5, 0.75])[:, None]
    gap = b * (1 + alpha * np.sin(2 * np.pi * s))
    pressed = SDOF.output_values(lanes, np.stack([gap + 0.1, np.zeros_like(s)]), s)
    np.testing.assert_allclose(pressed["mesh_force"][:, 0], [0.4 / 3, 0.4 / 3, 0.2 / 3, 0.2 / 3], rtol=1e-14)
    assert np.isnan(pressed["dynamic_load_factor"]).all()  # f_m = 0
    # the contact state switches where x crosses +b(s) and -b(s), and only there
    for x, state in ((gap * (1 + 1e-9), 1), (gap * (1 - 1e-9), 0), (-gap * (1 - 1e-9), 0), (-gap * (1 + 1e-9), -1)):
        values = SDOF.output_values(lanes, np.stack([x, np.full_like(s, 0.5)]), s)
        assert (values["mesh_contact"] == state).all()
        if state == 0:  # separated: only the damper acts
            np.testing.assert_allclose(values["mesh_force"], 2 * 0.05 * 0.5, rtol=1e-15)
    # a diverged lane's NaN records stay NaN, also its contact state
    lost = SDOF.output_values(lanes, np.full((2, 4, 1), np.nan), s)
    assert all(np.isnan(v).all() for v in lost.values())


def test_statically_loaded_sdof_and_multi_clearance_settle_to_the_static_balance():
    """f_h = 0, kappa = 0, from rest: the sdof mesh force settles to f_m (x = b + f_m). 3-DOF, with
    every acceleration zero: Y'' = 0 gives mesh = f_m (f_a = 0), Y_i'' = 0 gives bearing forces
    f_1 - mu_1 mesh and f_2 + mu_2 mesh (each bearing carries its preload and the mesh force,
    mu_i = m_e / m_i)."""
    f_m = np.array([0.05, 0.4])
    out, series = outputs_of(SDOF, {"Omega": np.ones(2), "f_m": f_m, "f_h": 0.0, "kappa": (0.0,), "b": 1.0},
                             transient=300)
    np.testing.assert_allclose(out["mesh_force"], f_m[:, None] * np.ones((1, 2 * N)), rtol=1e-12)
    np.testing.assert_allclose(series[:, :, 0], 1.0 + f_m[:, None] * np.ones((1, 2 * N)), rtol=1e-12)
    assert (out["mesh_contact"] == 1).all()

    out, series = outputs_of(MULTI, {"Omega": np.ones(2), "f_m": f_m, "f_h": 0.0, "kappa": (0.0,)}, transient=300)
    # Table-1 values by hand: m_e = I / (2 r_b^2) = 0.25 kg, m = 2 I / r_p^2, r_p = r_b / cos 20 deg
    mass = 2 * 8e-4 / (0.040 / math.cos(math.radians(20))) ** 2
    mu = 0.25 / mass
    assert mu == pytest.approx(0.2831, abs=1e-4)
    ones = np.ones((1, 2 * N))
    np.testing.assert_allclose(out["mesh_force"], f_m[:, None] * ones, rtol=1e-10)
    np.testing.assert_allclose(out["bearing_force_1"], (0.15 - mu * f_m)[:, None] * ones, rtol=1e-10)
    np.testing.assert_allclose(out["bearing_force_2"], (0.15 + mu * f_m)[:, None] * ones, rtol=1e-10)
    np.testing.assert_allclose(series[:, :, 0], 1.0 + f_m[:, None] * ones, rtol=1e-10)
    for name in ("mesh_contact", "bearing_contact_1", "bearing_contact_2"):
        assert (out[name] == 1).all()


def test_friction_outputs_against_the_potential_energy_stiffness_and_the_pitch_point():
    """At rest at x = b(s) + f_m / k(s), with k(s) from the potential-energy stiffness evaluated
    directly, the mesh force is f_m at every phase (static balance). At the pitch point in single
    contact V_s = 0, so mu = 0.05 and KN_i = r_bi tan(alpha_w): h = 0.05 m_e tan(alpha_w)
    (r_b1^2 / I_1 + r_b2^2 / I_2) = 0.05 tan(20 deg), for any inertias, on the side after the
    reversal (h > 0 after the pitch point)."""
    params = {"Omega": np.array([1.0, 1.0]), "friction": np.array(["buckingham", "none"], dtype=object),
              "inertia_pinion": 0.6, "backlash_alpha": 0.2}
    lanes = FRICTION.lane_arrays(params)
    g = {name: lanes[name][0] for name in GEOMETRY}
    pair, k_mean, _ = operating_point(g)
    pitch = pair.pitch_phase
    s = np.array([0.1, 0.45, 0.8, 0.97, pitch])
    k = mesh_stiffness(pair, s, g["youngs_modulus"], g["poisson_ratio"]).total / k_mean
    f_m = lanes["f_m"][0]
    gap = lanes["b"][0] * (1 + 0.2 * np.sin(2 * np.pi * s))
    x = np.repeat((gap + f_m / k)[:, None], 2, axis=1)
    phase = np.repeat(s[:, None], 2, axis=1)
    values = FRICTION.output_values(lanes, np.stack([x, np.zeros_like(x)]), phase)
    np.testing.assert_allclose(values["mesh_force"], f_m, rtol=1e-12)
    # read 1e-12 cycles after the reversal, where mu's 0.002 sqrt(|V_s|) adds ~1e-9
    assert values["friction_term"][-1, 0] == pytest.approx(0.05 * math.tan(math.radians(20)), rel=1e-6)
    assert (values["friction_term"][:, 1] == 0).all()
    np.testing.assert_allclose(values["friction_force"], values["friction_term"] * f_m, rtol=1e-12)
    assert (values["mesh_contact"] == 1).all()


def test_friction_series_outputs_follow_the_sample_phases():
    """Along an integrated series, the mesh force is k(j/N) f(x, b(j/N)) + 2 xi x' with the
    potential-energy stiffness evaluated directly at each sample's phase."""
    params = {"Omega": np.array([1.3]), "backlash_alpha": 0.2}
    out, series = outputs_of(FRICTION, params, transient=20, kept=1)
    lanes = FRICTION.lane_arrays(params)
    g = {name: lanes[name][0] for name in GEOMETRY}
    pair, k_mean, _ = operating_point(g)
    s = np.arange(N) / N
    k = mesh_stiffness(pair, s, g["youngs_modulus"], g["poisson_ratio"]).total / k_mean
    gap = lanes["b"][0] * (1 + 0.2 * np.sin(2 * np.pi * s))
    x, v = series[0, :, 0], series[0, :, 1]
    expected = k * (x - np.clip(x, -gap, gap)) + 2 * lanes["xi"][0] * v
    np.testing.assert_allclose(out["mesh_force"][0], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    assert np.ptp(k) > 0.5  # single and double contact are both sampled


def test_pipeline_stores_the_outputs_of_every_series_sample(tiny, monkeypatch):
    from pipeline import plan as plan_module
    from pipeline.plan import make_plan
    from pipeline.run import run_study
    from pipeline.store import build_template

    path = run_study(tiny())
    ds = xr.open_zarr(path)
    assert ds.output.values.tolist() == ["mesh_force", "dynamic_load_factor", "mesh_contact"]
    assert ds.output_units.values.tolist() == ["1", "1", "1"]
    assert ds.series_output.chunks == ((1, 1), (16 * N,), (3,))
    force = ds.series_output.sel(output="mesh_force")  # (series_point, sample)
    # quickstart: kappa_1 = 0.2, psi_1 = 0, b = 1
    x, v = ds.series.sel(state="x").values, ds.series.sel(state="v").values
    k = 1 + 0.2 * np.cos(2 * np.pi * ds.sample_phase.values)
    xi = ds.series_damping.values.astype(float)[:, None]
    expected = k * (x - np.clip(x, -1.0, 1.0)) + 2 * xi * v
    np.testing.assert_allclose(force.values, expected, rtol=1e-12, atol=1e-14)
    f_m = 0.2 * ds.force_ratio.sel(load_case=ds.series_load_case.values).values[:, None]
    np.testing.assert_allclose(ds.series_output.sel(output="dynamic_load_factor").values, force.values / f_m,
                               rtol=1e-14)
    # both points separate and come back into drive-side contact; never back-side
    contact = ds.series_output.sel(output="mesh_contact").values
    np.testing.assert_array_equal(contact, (x > 1.0).astype(float))
    assert ((contact == 0).any(axis=1) & (contact == 1).any(axis=1)).all()

    # a model without outputs gets no series_output
    bare = replace(SDOF, outputs=(), output_values=None)
    monkeypatch.setattr(plan_module, "get_model", lambda name, module=None: bare)
    template = build_template(make_plan(tiny()))
    assert "series_output" not in template and "output" not in template.coords and "series" in template


def test_series_that_share_every_parameter_get_their_own_outputs():
    # e.g. series points that differ in their initial state only: one parameter lane, three series
    model = get_model("friction_sdof")
    params = {"Omega": 1.0856}
    out = integrate_lanes(model, {"Omega": np.full(3, 1.0856)}, RK4Settings(transient_periods=20, kept_periods=2),
                          np.array([[0.0, 1.5, -0.5], [0.0, 0.0, 0.0]]), series_lanes=[0, 1, 2])
    shared = series_outputs(model, params, out.series, 256)
    per_lane = series_outputs(model, {"Omega": np.full(3, 1.0856)}, out.series, 256)
    np.testing.assert_array_equal(shared, per_lane)
    assert np.isfinite(shared).all()
