"""Involute geometry against textbook hand calculations and an independent involute solve."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from gearmodels.physics.geometry import SpurGear, SpurPair

DEG20 = math.radians(20.0)


def seed000_pair():
    return SpurPair(SpurGear(30, 3e-3, 0.02), SpurGear(45, 3e-3, 0.02))


def seed001_pair():
    return SpurPair(SpurGear(21, 5e-3, 0.05, 0.35), SpurGear(84, 5e-3, 0.05, 0.35, internal=True))


def test_contact_ratio_of_the_standard_external_pair_by_hand():
    m, alpha = 3e-3, DEG20
    r1, r2 = 30 * m / 2, 45 * m / 2                  # 45 mm, 67.5 mm
    rb1, rb2 = r1 * math.cos(alpha), r2 * math.cos(alpha)
    ra1, ra2 = r1 + m, r2 + m                        # 48 mm, 70.5 mm
    a = r1 + r2                                      # 112.5 mm, so alpha_w = alpha
    eps = (math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - a * math.sin(alpha)) / (
        math.pi * m * math.cos(alpha))
    pair = seed000_pair()
    assert pair.pinion.tip_radius == pytest.approx(0.048, rel=1e-14)
    assert pair.gear.base_radius == pytest.approx(rb2, rel=1e-14)
    assert pair.working_centre_distance == pytest.approx(a, rel=1e-14)
    assert pair.contact_ratio == pytest.approx(eps, rel=1e-12)
    assert pair.contact_ratio == pytest.approx(1.6947, abs=5e-5)


def test_contact_ratio_of_the_internal_pair_by_hand():
    m, alpha = 5e-3, 0.35
    r1, r2 = 21 * m / 2, 84 * m / 2                  # 52.5 mm, 210 mm
    rb1, rb2 = r1 * math.cos(alpha), r2 * math.cos(alpha)
    ra1, ra2 = r1 + m, r2 - m                        # the ring's tip circle lies inside its pitch circle
    a = r2 - r1                                      # 157.5 mm
    eps = (math.sqrt(ra1**2 - rb1**2) - math.sqrt(ra2**2 - rb2**2) + a * math.sin(alpha)) / (
        math.pi * m * math.cos(alpha))
    pair = seed001_pair()
    assert pair.gear.tip_radius == pytest.approx(ra2, rel=1e-14)
    assert pair.line_of_action_length == pytest.approx(a * math.sin(alpha), rel=1e-14)
    assert pair.contact_ratio == pytest.approx(eps, rel=1e-12)


@pytest.mark.parametrize("z1, z2, x1, x2, internal", [(14, 40, 0.3, 0.2, False),
                                                      (18, 25, 0.5, -0.3, False),
                                                      (21, 84, 0.2, 0.5, True)])
def test_working_pressure_angle_of_shifted_pairs(z1, z2, x1, x2, internal):
    m, alpha = 2e-3, DEG20
    inv = lambda angle: math.tan(angle) - angle
    sign = -1 if internal else 1                     # textbook: (x2 - x1)/(z2 - z1) for internal pairs
    target = inv(alpha) + 2 * math.tan(alpha) * (x2 + sign * x1) / (z2 + sign * z1)
    alpha_w = brentq(lambda angle: inv(angle) - target, 1e-3, 1.5, xtol=1e-15)
    pair = SpurPair(SpurGear(z1, m, 0.01, profile_shift=x1),
                    SpurGear(z2, m, 0.01, profile_shift=x2, internal=internal))
    assert pair.working_pressure_angle == pytest.approx(alpha_w, rel=1e-12)
    a = (z2 + sign * z1) * m / 2 * math.cos(alpha) / math.cos(alpha_w)
    assert pair.working_centre_distance == pytest.approx(a, rel=1e-12)
    rb1, rb2 = z1 * m / 2 * math.cos(alpha), z2 * m / 2 * math.cos(alpha)
    ra1 = z1 * m / 2 + (1 + x1) * m
    ra2 = z2 * m / 2 + sign * (1 + sign * x2) * m
    eps = (math.sqrt(ra1**2 - rb1**2) + sign * math.sqrt(ra2**2 - rb2**2)
           - sign * a * math.sin(alpha_w)) / (math.pi * m * math.cos(alpha))
    assert pair.contact_ratio == pytest.approx(eps, rel=1e-12)


def test_a_wider_centre_distance_sets_the_working_pressure_angle():
    pair = SpurPair(SpurGear(30, 3e-3, 0.02), SpurGear(45, 3e-3, 0.02), centre_distance=0.113)
    alpha_w = math.acos(0.1125 * math.cos(DEG20) / 0.113)
    assert pair.working_pressure_angle == pytest.approx(alpha_w, rel=1e-14)
    assert pair.N1P == pytest.approx(0.045 * math.cos(DEG20) * math.tan(alpha_w), rel=1e-14)


@pytest.mark.parametrize("make_pair", [seed000_pair, seed001_pair])
def test_pairs_in_contact_over_the_mesh_cycle(make_pair):
    pair = make_pair()
    eps = pair.contact_ratio
    n = 20000
    phase = (np.arange(n) + 0.5) / n                 # midpoints: no sample on a zone boundary
    contact = pair.contact_positions(phase)
    count = contact.in_contact.sum(axis=0)
    assert set(np.unique(count)) == {1, 2}
    assert np.mean(count == 2) == pytest.approx(eps - 1, abs=1.0 / n)
    assert np.mean(count) == pytest.approx(eps, abs=1.0 / n)
    assert np.all(count[phase < eps - 1] == 2) and np.all(count[phase > eps - 1] == 1)
    np.testing.assert_array_equal(pair.zone_boundaries, [0.0, eps - 1])
    leaving = pair.zone_boundaries[1]               # the leaving pair counts at B, not just after it
    assert pair.contact_positions(leaving).in_contact[1]
    assert not pair.contact_positions(leaving + 1e-12).in_contact[1]
    touching = contact.in_contact
    lengths = (contact.KN2 - contact.KN1 if pair.gear.internal else contact.KN1 + contact.KN2)[touching]
    np.testing.assert_allclose(lengths, pair.line_of_action_length, rtol=1e-12)


@pytest.mark.parametrize("make_pair", [seed000_pair, seed001_pair])
def test_pure_rolling_at_the_pitch_point(make_pair):
    pair = make_pair()
    w1 = 157.0
    kin = pair.kinematics(pair.pitch_phase, w1)
    at_pitch = np.nanargmin(np.abs(kin.sliding_velocity))
    rolling = w1 * pair.pinion.base_radius * math.tan(pair.working_pressure_angle)
    assert kin.sliding_velocity[at_pitch] == pytest.approx(0.0, abs=1e-12 * rolling)
    assert kin.rolling_velocity_pinion[at_pitch] == pytest.approx(rolling, rel=1e-12)
    assert kin.rolling_velocity_gear[at_pitch] == pytest.approx(rolling, rel=1e-12)
    before = pair.kinematics(pair.pitch_phase - 1e-3, w1).sliding_velocity[at_pitch]
    after = pair.kinematics(pair.pitch_phase + 1e-3, w1).sliding_velocity[at_pitch]
    assert before < 0.0 < after


def test_contact_radii_run_from_the_start_of_active_profile_to_the_tips():
    pair = seed000_pair()
    alpha, a = DEG20, 0.1125
    rb1, rb2, ra1, ra2 = 0.045 * math.cos(alpha), 0.0675 * math.cos(alpha), 0.048, 0.0705
    # start of the pinion's active profile: where the gear tip meets the line of action
    r_sap = math.hypot(rb1, a * math.sin(alpha) - math.sqrt(ra2**2 - rb2**2))
    contact = pair.contact_positions(np.linspace(0.0, 1.0, 4001))
    radius_1 = contact.contact_radius_pinion[contact.in_contact]
    assert radius_1.min() == pytest.approx(r_sap, rel=1e-12)
    leaving = pair.contact_positions(pair.zone_boundaries[1])
    assert leaving.contact_radius_pinion[1] == pytest.approx(ra1, rel=1e-12)
    assert radius_1.max() < ra1
    np.testing.assert_allclose(radius_1, np.hypot(rb1, contact.KN1[contact.in_contact]), rtol=1e-14)
    entering = pair.contact_positions(0.0)
    assert entering.contact_radius_gear[0] == pytest.approx(ra2, rel=1e-12)


@pytest.mark.parametrize("build, message", [
    (lambda: SpurGear(14, 3e-3, 0.02), r"SpurGear.profile_shift = 0 undercuts a 14-tooth gear"),
    (lambda: SpurGear(0, 3e-3, 0.02), r"SpurGear.teeth = 0: allowed a positive integer"),
    (lambda: SpurGear(20, 3e-3, 0.02, profile_shift=1.5), r"pointed"),
    (lambda: SpurGear(200, 3e-3, 0.02, profile_shift=-8.0), r"tip circle .* inside the base circle"),
    (lambda: SpurPair(SpurGear(60, 3e-3, 0.02, profile_shift=-1.5), SpurGear(60, 3e-3, 0.02, profile_shift=-1.5)),
     r"SpurPair profile shifts \(x1 \+ x2 = -3\) leave no working pressure angle"),
    (lambda: SpurGear(21, 5e-3, 0.05, 0.35, internal=True), r"internal tip circle .* inside the base circle"),
    (lambda: SpurPair(SpurGear(84, 5e-3, 0.05, internal=True), SpurGear(21, 5e-3, 0.05)),
     r"SpurPair.pinion.internal = True"),
    (lambda: SpurPair(SpurGear(30, 3e-3, 0.02, addendum_coeff=0.5), SpurGear(45, 3e-3, 0.02, addendum_coeff=0.5)),
     r"contact ratio 0.906\d < 1"),
    (lambda: SpurPair(SpurGear(30, 3e-3, 0.02), SpurGear(45, 3e-3, 0.02), centre_distance=0.112),
     r"SpurPair.centre_distance = 0.112: allowed >= the zero-backlash value 0.1125"),
])
def test_invalid_gears_are_refused_with_one_line_messages(build, message):
    with pytest.raises(ValueError, match=message) as error:
        build()
    assert "\n" not in str(error.value)
