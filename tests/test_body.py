"""Rigid-body dynamics: conservation laws, free fall, quaternion norm, no gimbal lock."""

import math
from dataclasses import replace

import numpy as np
import pytest

from mfi.body import euler_from_quat, hover_state, quat_from_euler, rotation_matrix
from mfi.model import AeroTerms
from mfi.sim import simulate


@pytest.fixture(scope="module")
def vacuum(model):
    """The reference body with every aerodynamic term off: a torque-free body in gravity."""
    return replace(model, terms=AeroTerms(False, False, False))


def _schedule(n, f=130.0):
    return np.tile([0.0, 0.0, 0.0, f], (n, 1))


def test_torque_free_rotation_conserves_energy_and_angular_momentum(vacuum):
    x0 = hover_state(attitude_rad=(0.3, -0.5, 1.0), omega_b_radps=(40.0, 25.0, -30.0))
    rec = simulate(vacuum, x0, _schedule(40))
    inertia = vacuum.preset.body.inertia
    w = rec.states[:, 10:13]
    energy = 0.5 * np.sum(inertia * w * w, axis=1)
    L_w = np.einsum("kij,kj->ki", rotation_matrix(rec.states[:, 6:10]), inertia * w)
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    np.testing.assert_allclose(L_w, np.broadcast_to(L_w[0], L_w.shape), rtol=0,
                               atol=1e-9 * np.linalg.norm(L_w[0]))
    # the rotation is far from trivial: the rates change a lot (intermediate-axis tumbling)
    assert np.ptp(w, axis=0).max() > 10.0


def test_free_fall_matches_minus_g_t_squared_over_two(vacuum):
    x0 = hover_state(velocity_mps=(0.1, -0.05, 0.2))
    rec = simulate(vacuum, x0, _schedule(20))
    t = rec.t_s
    g = vacuum.g
    np.testing.assert_allclose(rec.states[:, 2], 0.2 * t - 0.5 * g * t * t, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(rec.states[:, 0], 0.1 * t, rtol=1e-12)
    np.testing.assert_allclose(rec.states[:, 5], 0.2 - g * t, rtol=1e-12)


def test_quaternion_norm_stays_one_in_flapping_flight(model):
    x0 = hover_state(attitude_rad=(0.4, 0.2, -0.3), omega_b_radps=(20.0, -10.0, 5.0))
    rng = np.random.default_rng(3)
    U = np.column_stack([rng.uniform(-1, 1, (30, 3)), np.full(30, 130.0)])
    rec = simulate(model, x0, U)
    np.testing.assert_allclose(np.linalg.norm(rec.states[:, 6:10], axis=1), 1.0, atol=1e-14)


def test_attitude_passes_through_pitch_90_degrees_without_gimbal_lock(vacuum):
    # spin about the pitch (principal y) axis from pitch 60 deg through 90 deg to beyond
    rate = 2 * math.pi * 5.0  # rad/s
    x0 = hover_state(attitude_rad=(0.0, math.radians(60), 0.0), omega_b_radps=(0.0, rate, 0.0))
    rec = simulate(vacuum, x0, _schedule(13))
    angle = math.radians(60) + rate * rec.t_s
    assert angle[-1] > math.radians(120)
    expected = np.array([[math.cos(a / 2), 0.0, math.sin(a / 2), 0.0] for a in angle])
    np.testing.assert_allclose(rec.states[:, 6:10], expected, atol=1e-10)


def test_euler_roundtrip_and_convention():
    for rpy in [(0.3, -0.2, 1.0), (-1.0, 0.7, -2.5), (0.0, 0.0, 0.0)]:
        np.testing.assert_allclose(euler_from_quat(quat_from_euler(*rpy)), rpy, atol=1e-12)
    # positive pitch tilts the nose down and z_b forward (docs/spec.md section 1)
    R = rotation_matrix(quat_from_euler(0.0, 0.3, 0.0))
    assert R[2, 0] < 0 and R[0, 2] > 0


def test_rotation_matrix_of_one_quaternion_is_the_batch_one_bit_for_bit():
    """The float path for a single (4,) quaternion (the filters' hot path) does the batch
    path's arithmetic: equal bit for bit, unnormalised inputs included, and orthonormal."""
    Q = np.random.default_rng(7).normal(size=(500, 4))
    batch = rotation_matrix(Q)
    one = np.array([rotation_matrix(q) for q in Q])
    assert np.array_equal(batch, one)
    assert np.allclose(one @ np.swapaxes(one, 1, 2), np.eye(3), atol=1e-12)
