"""Friction coefficients and mesh friction arms against hand calculations."""

import math

import numpy as np
import pytest

from gearmodels.physics.friction import (buckingham_mu, friction_arm, hertz_half_width, hertz_pressure,
                                 xu_kahraman_mesh_mu, xu_kahraman_mu)
from gearmodels.physics.geometry import SpurGear, SpurPair


def seed000_pair():
    return SpurPair(SpurGear(30, 3e-3, 0.02), SpurGear(45, 3e-3, 0.02))


def test_buckingham_at_stated_sliding_speeds():
    expected = [0.05, 0.05 * math.exp(-0.125) + 0.002, 0.05 * math.exp(-0.5) + 0.004,
                0.05 * math.exp(-0.5) + 0.004]
    np.testing.assert_allclose(buckingham_mu(np.array([0.0, 1.0, 4.0, -4.0])), expected, rtol=1e-15)


def test_xu_kahraman_at_a_stated_operating_point():
    # SR 0.3, P_h 1 GPa, V_e 10 m/s, nu_0 10 mPa s, R 10 mm, S 0.3 um, by hand in the paper's units
    shear = 0.3 * 1.0 * math.log10(10.0)
    f = -8.916465 - 0.354068 * shear + 2.812084 * math.exp(-shear) + 0.620305 * math.exp(0.3)
    expected = (math.exp(f) * 1.0**1.03303 * 0.3**1.036077 * 10.0**-0.100601 * 10.0**0.752755
                * 0.01**-0.390958)
    mu = xu_kahraman_mu(-0.3, 1e9, 10.0, 0.01, 0.01, 0.3e-6)
    assert mu == pytest.approx(expected, rel=1e-13)
    assert 0.01 < mu < 0.05  # the magnitude of EHL gear friction
    assert xu_kahraman_mu(0.0, 1e9, 10.0, 0.01, 0.01, 0.3e-6) == 0.0


def test_hertz_line_contact_by_hand():
    w, radius, steel_e, steel_nu = 1e5, 0.01, 206e9, 0.3  # 2 kN over 20 mm
    contact_modulus = steel_e / (2 * (1 - steel_nu**2))    # seed 001's E / (2 (1 - mu^2))
    p0 = hertz_pressure(w, radius, steel_e, steel_nu, steel_e, steel_nu)
    assert p0 == pytest.approx(math.sqrt(w * contact_modulus / (math.pi * radius)), rel=1e-14)
    assert p0 == pytest.approx(600.24e6, rel=1e-5)
    half_width = hertz_half_width(w, radius, steel_e, steel_nu, steel_e, steel_nu)
    assert p0 == pytest.approx(2 * w / (math.pi * half_width), rel=1e-14)  # elliptic distribution


def hand_arm(pair, travel, w1):
    """sign(V_s) mu KN_i of the tooth ``travel`` base pitches past A, with Buckingham's mu."""
    kn1 = pair.N1A + travel * pair.base_pitch
    kn2 = pair.line_of_action_length - kn1
    sliding = w1 * kn1 - w1 * 30 / 45 * kn2
    mu = 0.05 * math.exp(-0.125 * abs(sliding)) + 0.002 * math.sqrt(abs(sliding))
    return math.copysign(mu, sliding) * kn1, math.copysign(mu, sliding) * kn2


def test_friction_arm_is_seed000_sum_over_the_pairs_in_contact():
    pair, w1 = seed000_pair(), 200.0
    eps = pair.contact_ratio
    phase = np.array([0.1, 0.5, 0.8, 0.95])
    full_load_each = pair.contact_positions(phase).in_contact.astype(float)
    arm_1, arm_2 = friction_arm(pair, phase, w1, load_share=full_load_each)
    for k, s in enumerate(phase):
        pairs = [s, s + 1] if s < eps - 1 else [s]   # M_i(t) + M_i(t + T) in double contact
        expected = np.sum([hand_arm(pair, travel, w1) for travel in pairs], axis=0)
        assert (arm_1[k], arm_2[k]) == pytest.approx(tuple(expected), rel=1e-12)


def test_equal_sharing_averages_the_pairs_in_double_contact():
    pair, w1 = seed000_pair(), 200.0
    phase = np.array([0.05, 0.3, 0.6])               # all in double contact
    shared = np.array(friction_arm(pair, phase, w1))
    alone = [np.array(friction_arm(pair, phase, w1, load_share=np.eye(2)[j][:, None] * np.ones(3)))
             for j in range(2)]
    np.testing.assert_allclose(shared, 0.5 * (alone[0] + alone[1]), rtol=1e-14)


def test_friction_reverses_at_the_pitch_point():
    pair = seed000_pair()
    s_p = pair.pitch_phase
    assert s_p > pair.contact_ratio - 1               # P lies in the single-contact zone
    before, at, after = (np.array(friction_arm(pair, s, 200.0)) for s in (s_p - 1e-4, s_p, s_p + 1e-4))
    assert np.all(before < 0.0) and np.all(after > 0.0)
    np.testing.assert_array_equal(at, 0.0)


def test_xu_kahraman_over_the_mesh_follows_the_contact_state():
    pair, w1, load = seed000_pair(), 300.0, 2000.0
    steel = (206e9, 0.3, 206e9, 0.3)
    s = 0.8                                            # single contact
    mu = xu_kahraman_mesh_mu(pair, s, w1, load, *steel, 0.01, 0.3e-6)
    kn1 = pair.N1A + s * pair.base_pitch
    kn2 = pair.line_of_action_length - kn1
    radius = kn1 * kn2 / (kn1 + kn2)
    mean_velocity = 0.5 * (w1 * kn1 + w1 * 30 / 45 * kn2)
    sliding = w1 * kn1 - w1 * 30 / 45 * kn2
    expected = xu_kahraman_mu(sliding / mean_velocity, hertz_pressure(load / 0.02, radius, *steel),
                              mean_velocity, 0.01, radius, 0.3e-6)
    assert mu[0] == pytest.approx(expected, rel=1e-12)
    assert np.isnan(mu[1])
    arm_1, _ = friction_arm(pair, s, w1, mu_model=mu)
    assert arm_1 == pytest.approx(math.copysign(expected, sliding) * kn1, rel=1e-12)
