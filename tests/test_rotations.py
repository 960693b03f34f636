"""The rotations module as mathematics: known rotations, inverses, Euler round trips, and the
numpy and compiled twins equal to the last bit."""

import math

import numpy as np
import pytest

from mfi import rotations as rot
from mfi.slots import N_STATE, OMEGA, QUAT

RNG = np.random.default_rng(7)
#: unit quaternions with either sign of the scalar part
QS = [q / np.linalg.norm(q) for q in RNG.standard_normal((40, 4))]
#: ZYX attitudes away from the pitch singularity [rad]
EULERS = np.column_stack([RNG.uniform(-3.1, 3.1, 40), RNG.uniform(-1.5, 1.5, 40),
                          RNG.uniform(-3.1, 3.1, 40)])


def _conj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def test_known_rotations():
    e_x, e_y, e_z = np.eye(3)
    # yaw +90 deg turns x into y; roll +90 deg turns y into z; pitch +90 deg turns z into x
    cases = [((0.0, 0.0, math.pi / 2), e_x, e_y), ((math.pi / 2, 0.0, 0.0), e_y, e_z),
             ((0.0, math.pi / 2, 0.0), e_z, e_x)]
    for rpy, v, want in cases:
        q = rot.quat_from_euler(*rpy)
        np.testing.assert_allclose(rot.rotation_matrix(q) @ v, want, atol=1e-15)
        np.testing.assert_allclose(rot.rotate(*q, *v), want, atol=1e-15)
        np.testing.assert_allclose(rot.rotate_inv(*q, *want), v, atol=1e-15)
    np.testing.assert_array_equal(rot.quat_from_euler(0.0, 0.0, 0.0), [1.0, 0.0, 0.0, 0.0])
    # a half turn about z: the rotation vector (0, 0, pi), the quaternion (0, 0, 0, 1)
    np.testing.assert_allclose(rot.quat_from_rotvec([0.0, 0.0, math.pi]), [0, 0, 0, 1],
                               atol=1e-16)
    assert rot.tilt_deg(rot.quat_from_euler(0.0, 0.0, 1.0)) == pytest.approx(0.0, abs=1e-12)
    assert rot.tilt_deg(rot.quat_from_euler(math.radians(30), 0.0, 2.0)) == pytest.approx(30.0)


def test_a_quaternion_times_its_inverse_is_the_identity():
    for q in QS:
        np.testing.assert_allclose(rot.quat_multiply(q, _conj(q)), [1, 0, 0, 0], atol=1e-15)
        np.testing.assert_allclose(rot.quat_multiply(_conj(q), q), [1, 0, 0, 0], atol=1e-15)
        R = rot.rotation_matrix(q)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0)
        # acos near 1: one ulp below 1 is 2 sqrt(2 eps) = 4e-8 rad
        assert rot.rotation_angle(q, q) == pytest.approx(0.0, abs=1e-7)
        assert rot.rotation_angle(q, -q) == pytest.approx(0.0, abs=1e-7)  # the double cover


def test_the_product_composes_the_rotations():
    for a, b in zip(QS[:20], QS[20:], strict=True):
        np.testing.assert_allclose(rot.rotation_matrix(rot.quat_multiply(a, b)),
                                   rot.rotation_matrix(a) @ rot.rotation_matrix(b), atol=1e-15)


def test_euler_round_trips():
    for rpy in EULERS:
        q = rot.quat_from_euler(*rpy)
        np.testing.assert_allclose(rot.euler_from_quat(q), rpy, atol=1e-12)
        x = np.zeros(N_STATE)
        x[QUAT] = q
        np.testing.assert_allclose(rot.euler_and_rates(x)[:3], rpy, atol=1e-12)
        assert rot.yaw_from_quat(q) == pytest.approx(rpy[2], abs=1e-12)
    # the vectorised form gives each row what the single form gives
    Q = np.array([rot.quat_from_euler(*rpy) for rpy in EULERS])
    np.testing.assert_array_equal(rot.euler_from_quat(Q),
                                  np.array([rot.euler_from_quat(q) for q in Q]))


def test_rotation_vectors_round_trip():
    for r in RNG.uniform(-1.0, 1.0, (30, 3)) * 3.0:
        if np.linalg.norm(r) >= math.pi:  # the shorter way round is another vector
            continue
        for exp in (rot.quat_from_rotvec, rot.quat_exp):
            q = exp(r)
            assert np.linalg.norm(q) == pytest.approx(1.0)
            np.testing.assert_allclose(rot.quat_log(q), r, atol=1e-13)
            np.testing.assert_allclose(rot.rotvec_of(q), r, atol=1e-13)
            assert rot.rotation_angle(QS[0], rot.quat_multiply(QS[0], q)) == pytest.approx(
                np.linalg.norm(r), abs=1e-7)
    np.testing.assert_array_equal(rot.quat_from_rotvec(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(rot.quat_exp(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])


def test_euler_rates_of_a_pure_yaw_rate():
    # level, turning about the body z axis (= world z): only the yaw angle moves
    np.testing.assert_allclose(rot.euler_rates(np.zeros(3), np.array([0.0, 0.0, 2.0])),
                               [0.0, 0.0, 2.0])
    # rolled 90 deg, a body y rate is a world z rate: the yaw moves
    np.testing.assert_allclose(rot.euler_rates(np.array([math.pi / 2, 0, 0]), [0, 1.5, 0]),
                               [0.0, 0.0, 1.5], atol=1e-15)


def test_skew_and_cross_are_the_cross_product():
    for v, w in RNG.standard_normal((10, 2, 3)):
        np.testing.assert_allclose(rot.skew(v) @ w, np.cross(v, w), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(rot.cross(*v, *w), np.cross(v, w), rtol=1e-14, atol=1e-15)


def test_compiled_and_numpy_twins_agree_to_the_last_bit():
    for a, b in zip(QS[:20], QS[20:], strict=True):
        assert tuple(rot.quat_multiply(a, b)) == rot.quat_mul(*a, *b)
        assert rot.yaw_from_quat(a) == rot.yaw_of(*a)
    for rpy in EULERS:
        x = np.zeros(N_STATE)
        x[QUAT] = rot.quat_from_euler(*rpy)
        x[OMEGA] = RNG.standard_normal(3)
        out = rot.euler_and_rates(x)
        assert tuple(rot.euler_rates(np.array(out[:3]), x[OMEGA])) == out[3:]


def test_the_old_names_are_the_same_functions():
    from mfi import body
    from mfi.control import errors, paper
    from mfi.experiments import hover
    from mfi.sensing import channel, process, sensors

    assert body.quat_from_euler is rot.quat_from_euler
    assert body.euler_from_quat is rot.euler_from_quat
    assert body.rotation_matrix is rot.rotation_matrix
    assert channel.quat_multiply is sensors.quat_multiply is rot.quat_multiply
    assert channel.quat_from_rotvec is rot.quat_from_rotvec
    assert channel.rotation_angle is rot.rotation_angle
    assert process.quat_log is rot.quat_log and process.skew is rot.skew
    assert errors.quat_mul is rot.quat_mul and errors.yaw_of is rot.yaw_of
    assert paper.euler_rates is rot.euler_rates
    assert hover.tilt_deg is rot.tilt_deg
