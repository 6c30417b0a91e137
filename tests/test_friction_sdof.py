"""Seed 000's friction model against an independent integration and its torsional derivation."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from gearmodels import RK4Settings, get_model, integrate_lanes
from gearmodels.physics.friction import buckingham_mu, friction_arm
from gearmodels.physics.mesh_stiffness import mesh_stiffness
from gearmodels.models.friction_sdof import GEOMETRY, operating_point, rhs
from gearmodels.params import ParameterError

MODEL = get_model("friction_sdof")


def geometry(lanes):
    return {name: lanes[name][0] for name in GEOMETRY}


@pytest.mark.parametrize("omega, alpha", [(2.3263, 0.0), (2.3263, 0.2), (0.5169, 0.0)],
                         ids=["B-period-1", "A-period-1", "B-superharmonic"])
def test_response_agrees_with_dop853_on_directly_evaluated_coefficients(omega, alpha):
    """Independent of the kernel's tables, the stiffness interpolant and the step nodes: scipy
    integrates zone by zone (restarting at every jump of k and h) and evaluates the potential-energy
    stiffness, the load shares and Buckingham friction afresh at every call."""
    params = {"Omega": np.array([omega]), "backlash_alpha": alpha, "friction": "buckingham"}
    n_periods = 12
    kernel = {n: integrate_lanes(MODEL, params, RK4Settings(steps_per_period=n, transient_periods=0,
                                                            kept_periods=n_periods), np.zeros(2)).poincare[0]
              for n in (1024, 4096)}
    lanes = MODEL.lane_arrays(params)
    g = geometry(lanes)
    pair, _, omega_n = operating_point(g)
    def total(s):
        return mesh_stiffness(pair, np.array([s]), g["youngs_modulus"], g["poisson_ratio"]).total[0]

    end_double = pair.contact_ratio - 1.0
    k_mean = (quad(total, 0.0, end_double, epsabs=0, epsrel=1e-13)[0]
              + quad(total, end_double + 1e-14, 1.0, epsabs=0, epsrel=1e-13)[0])
    speed = omega * omega_n / g["teeth_pinion"]
    i1, i2 = g["inertia_pinion"], g["inertia_gear"]
    rb1, rb2 = pair.pinion.base_radius, pair.gear.base_radius
    m_e = 1.0 / (rb1**2 / i1 + rb2**2 / i2)
    xi, f_m, f_h, b = (lanes[k][0] for k in ("xi", "f_m", "f_h", "b"))

    def rhs(t, y, inside):
        x, v = y
        stiffness = mesh_stiffness(pair, inside, g["youngs_modulus"], g["poisson_ratio"])
        share = stiffness.per_pair / stiffness.total
        arm_1, arm_2 = friction_arm(pair, inside, speed, share, buckingham_mu)
        h = m_e * (rb1 * arm_1[0] / i1 + rb2 * arm_2[0] / i2)
        gap = b * (1 + alpha * np.sin(omega * t))
        elastic = x - max(-gap, min(x, gap))
        k = stiffness.total[0] / k_mean
        return [v, f_m + f_h * omega**2 * np.sin(omega * t) - (1 + h) * (2 * xi * v + k * elastic)]

    period = 2 * np.pi / omega
    edges = np.array([0.0, pair.contact_ratio - 1.0, pair.pitch_phase, 1.0])
    y = np.zeros(2)
    poincare = []
    for n in range(n_periods):
        for start, end in zip(edges[:-1], edges[1:]):
            def zone_rhs(t, y, start=start, end=end):
                # the coefficients are smooth inside a zone; at its ends, the zone's one-sided limit
                inside = np.clip(np.array([t / period - n]), start + 1e-12, end - 1e-12)
                return rhs(t, y, inside)
            sol = solve_ivp(zone_rhs, ((n + start) * period, (n + end) * period), y, method="DOP853",
                            rtol=1e-11, atol=1e-12)
            y = sol.y[:, -1]
        poincare.append(y)
    # the kernel converges to the independent solution; at the tooth separations (kinks of the
    # backlash function, which the fixed steps do not locate) RK4 is second-order globally
    errors = {n: np.abs(k - np.array(poincare)).max() for n, k in kernel.items()}
    assert errors[4096] < 2e-5 and errors[1024] > 3 * errors[4096], errors


def test_friction_term_is_the_reduction_of_the_torsional_equations():
    """Seed 000's two torsional equations, with friction torques M_fi = F A_i, reduce to its
    dimensionless equation with h = m_e (r_b1 A_1 / I_1 + r_b2 A_2 / I_2); seed 000's printed
    KN_i / (m_i r_bi) must be read with m_i = I_i / r_bi^2 for this to balance."""
    inertia_pinion, inertia_gear, omega = 0.7, 2.5, 1.3
    params = {"Omega": np.array([omega]), "inertia_pinion": inertia_pinion, "inertia_gear": inertia_gear}
    lanes = MODEL.lane_arrays(params)
    g = geometry(lanes)
    pair, k_mean, omega_n = operating_point(g)
    b0, xi, f_m, f_h = 10e-6, lanes["xi"][0], lanes["f_m"][0], lanes["f_h"][0]
    rb1, rb2 = pair.pinion.base_radius, pair.gear.base_radius
    m_e = inertia_pinion * inertia_gear / (inertia_pinion * rb2**2 + inertia_gear * rb1**2)
    c_h = 2 * xi * math.sqrt(k_mean * m_e)
    speed = omega * omega_n / g["teeth_pinion"]
    phases = np.array([0.1, 0.5, 0.8, 0.95])  # double contact, single before and after the pitch point
    tau = 2 * np.pi * phases / omega
    t = tau / omega_n
    x, v = 1.7, -0.4  # in contact: x > b
    table = MODEL.kernel_tables(lanes, np.repeat(phases[:, None, None], 3, axis=1), phases[:, None], phases[:, None] + 1e-6)
    k = table[:, 0, 0, 0]
    h = table[:, 0, 1, 0]
    model_acc = np.array([rhs((x, v), (xi,), (k[i], h[i], f_m + f_h * omega**2 *
                         np.sin(omega * tau[i]), 1.0))[1] for i in range(phases.size)])
    # dimensional: X = x b0, X' = v b0 omega_n; the mean torques balance the mean load F_m
    force_mean = f_m * b0 * m_e * omega_n**2
    e_acc = -f_h * b0 * (omega * omega_n) ** 2 * np.sin(omega * omega_n * t)  # e = e_a sin(omega_h t)
    mesh_force = k * k_mean * (x - 1.0) * b0 + c_h * v * b0 * omega_n
    stiffness = mesh_stiffness(pair, phases, g["youngs_modulus"], g["poisson_ratio"])
    arm_1, arm_2 = friction_arm(pair, phases, speed, stiffness.per_pair / stiffness.total)
    th1_acc = (force_mean * rb1 - mesh_force * rb1 - mesh_force * arm_1) / inertia_pinion
    th2_acc = (-force_mean * rb2 + mesh_force * rb2 + mesh_force * arm_2) / inertia_gear
    X_acc = rb1 * th1_acc - rb2 * th2_acc - e_acc
    np.testing.assert_allclose(model_acc, X_acc / (b0 * omega_n**2), rtol=1e-9)
    assert np.abs(h).max() > 1e-2  # friction acts here, so the check covers the h term


def test_switching_phases_are_where_the_coefficients_jump():
    lanes = MODEL.lane_arrays({"Omega": np.array([1.0])})
    end_double, pitch = MODEL.switching_phases(lanes)[:, 0]
    s = np.array([end_double - 1e-9, end_double + 1e-9, pitch - 1e-9, pitch + 1e-9])
    curves = MODEL.cycle_curves(lanes, s)
    k = curves["mesh stiffness k / K_av"]["k"][:, 0]
    h = curves["friction term h"]["h"][:, 0]
    assert k[0] / k[1] > 1.4  # a pair leaves: the stiffness drops
    assert h[2] < 0 < h[3] and abs(h[2] + h[3]) < 1e-6  # friction reverses at the pitch point


def test_gear_data_is_checked():
    with pytest.raises(ParameterError, match="teeth_pinion must be a whole number"):
        MODEL.lane_arrays({"teeth_pinion": 30.5})
    with pytest.raises(ParameterError, match="contact ratio"):
        MODEL.lane_arrays({"teeth_pinion": 80, "teeth_gear": 100, "pressure_angle": 14.5})
