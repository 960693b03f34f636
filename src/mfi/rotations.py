"""Quaternion and rotation helpers of the whole package, numpy and compiled side by side.

Conventions (docs/spec.md section 1): a unit quaternion ``q = (w, x, y, z)``, scalar first,
rotates body vectors into the world, ``R_WB = R(q)``; Euler angles are ZYX,
``R_WB = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]; a rotation vector ``r`` [rad] is the rotation by
``|r|`` about ``r / |r|``, ``q = exp(r / 2)``.

The ``njit`` helpers (:func:`cross`, :func:`rotate`, :func:`rotate_inv`, :func:`quat_mul`,
:func:`yaw_of`, :func:`euler_and_rates`) take and return scalars and tuples, so that the compiled
flight loop and laws allocate nothing; the numpy helpers take arrays.  The twins
(:func:`quat_mul` and :func:`quat_multiply`, :func:`yaw_of` and :func:`yaw_from_quat`, the rates
of :func:`euler_and_rates` and :func:`euler_rates`) do the same floating-point operations in the
same order (``tests/test_rotations.py`` holds them equal to the last bit); :func:`rotate` and
:func:`rotation_matrix` are the same rotation computed differently (agreeing to rounding).  Two
pairs do the same mathematics with different rounding and stay apart because stored outputs were
computed with each (merging them would move those outputs in the last bits):
:func:`quat_from_rotvec` (the sensors and estimators) and :func:`quat_exp` (the minimum-time
study), :func:`quat_log` and :func:`rotvec_of`.

A foundation module: it imports only numpy, :mod:`mfi.jit` (numba's ``njit``, the kernel cache
configured) and :mod:`mfi.slots`, so that every floor can use it.
"""

from __future__ import annotations

import math

import numpy as np

from mfi.jit import njit
from mfi.slots import OMEGA0, QUAT0

__all__ = ["cross", "rotate", "rotate_inv", "quat_mul", "yaw_of", "euler_and_rates",
           "quat_multiply", "quat_from_euler", "rotation_matrix", "euler_from_quat",
           "yaw_from_quat", "euler_rates", "quat_from_rotvec", "quat_exp", "quat_log",
           "rotvec_of", "rotation_angle", "tilt_deg", "skew"]


# ---- compiled, on scalars ----------------------------------------------------------------------

@njit(cache=True)
def cross(a0, a1, a2, b0, b1, b2):
    """Cross product ``a x b`` of two 3-vectors given by their components; a tuple."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def rotate(qw, qx, qy, qz, v0, v1, v2):
    """``R(q / |q|) v``: body vector to world.

    The quaternion is normalised here because RK4 stages evaluate the vector field at states
    whose quaternion is off unit length by O(h^2); the rotation must stay a rotation there.
    """
    n2 = qw * qw + qx * qx + qy * qy + qz * qz
    # a state blown up within a wingbeat (an absurd impulse) can reach a zero quaternion at an
    # RK4 stage: NaN then ends the flight as non-finite at the wingbeat's end, where compiled
    # code's ZeroDivisionError would end the program
    s = 1.0 / math.sqrt(n2) if n2 > 0.0 else math.nan
    qw, qx, qy, qz = qw * s, qx * s, qy * s, qz * s
    # v + 2 w (u x v) + 2 u x (u x v), u = (qx, qy, qz)
    t0, t1, t2 = cross(qx, qy, qz, v0, v1, v2)
    t0, t1, t2 = 2.0 * t0, 2.0 * t1, 2.0 * t2
    c0, c1, c2 = cross(qx, qy, qz, t0, t1, t2)
    return v0 + qw * t0 + c0, v1 + qw * t1 + c1, v2 + qw * t2 + c2


@njit(cache=True)
def rotate_inv(qw, qx, qy, qz, v0, v1, v2):
    """``R(q)^T v``: world vector to body."""
    return rotate(qw, -qx, -qy, -qz, v0, v1, v2)


@njit(cache=True)
def quat_mul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product ``a (x) b`` of two quaternions given by their components; a tuple
    (the compiled twin of :func:`quat_multiply`)."""
    return (a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3, a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1, a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0)


@njit(cache=True)
def yaw_of(q0, q1, q2, q3):
    """ZYX yaw [rad] in (-pi, pi] of a unit quaternion (the compiled twin of
    :func:`yaw_from_quat`)."""
    return math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))


@njit(cache=True)
def euler_and_rates(x):
    """ZYX ``(roll, pitch, yaw)`` [rad] of the quaternion of state ``x`` (13,), normalised here,
    and their rates ``(roll', pitch', yaw')`` [rad/s] from its body rates; a 6-tuple.

    The rates are :func:`euler_rates`'s arithmetic; the angles come straight from the
    quaternion (not through :func:`rotation_matrix`, so they may differ from
    :func:`euler_from_quat` in the last bit).
    """
    q0, q1, q2, q3 = x[QUAT0], x[QUAT0 + 1], x[QUAT0 + 2], x[QUAT0 + 3]
    s = 1.0 / math.sqrt(q0 ** 2 + q1 ** 2 + q2 ** 2 + q3 ** 2)
    w, qx, qy, qz = q0 * s, q1 * s, q2 * s, q3 * s
    pitch = math.asin(min(max(-2.0 * (qx * qz - w * qy), -1.0), 1.0))
    roll = math.atan2(2.0 * (qy * qz + w * qx), 1.0 - 2.0 * (qx * qx + qy * qy))
    yaw = math.atan2(2.0 * (qx * qy + w * qz), 1.0 - 2.0 * (qy * qy + qz * qz))
    wx, wy, wz = x[OMEGA0], x[OMEGA0 + 1], x[OMEGA0 + 2]
    sr, cr, tp, cp = math.sin(roll), math.cos(roll), math.tan(pitch), math.cos(pitch)
    return (roll, pitch, yaw, wx + sr * tp * wy + cr * tp * wz, cr * wy - sr * wz,
            (sr * wy + cr * wz) / cp)


# ---- numpy, on arrays ----------------------------------------------------------------------------

def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a (x) b`` of quaternions (4,) scalar first; returns (4,)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` [rad]; shape (4,)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr])


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """``R_WB`` of quaternions ``q`` (..., 4), normalised here; returns (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    if q.shape == (4,):  # one quaternion (the filters' hot path): the same arithmetic, as floats
        w, x, y, z = (q / np.linalg.norm(q, axis=-1, keepdims=True)).tolist()
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    w, x, y, z = np.moveaxis(q / np.linalg.norm(q, axis=-1, keepdims=True), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def euler_from_quat(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of quaternions (..., 4); returns (..., 3)."""
    R = rotation_matrix(q)
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([roll, pitch, yaw], -1)


def yaw_from_quat(q: np.ndarray) -> float:
    """ZYX yaw [rad] in (-pi, pi] of a unit quaternion (4,) (the numpy twin of :func:`yaw_of`:
    ``v ** 2`` of a float is ``v * v`` exactly)."""
    return math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] ** 2 + q[3] ** 2))


def euler_rates(rpy: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    """ZYX Euler angle rates ``(roll', pitch', yaw')`` [rad/s] of the attitude ``rpy`` (3,) [rad]
    from body rates ``omega_b`` (3,) [rad/s]; returns (3,)."""
    r, p, _ = rpy
    wx, wy, wz = omega_b
    sr, cr, tp, cp = math.sin(r), math.cos(r), math.tan(p), math.cos(p)
    return np.array([wx + sr * tp * wy + cr * tp * wz, cr * wy - sr * wz,
                     (sr * wy + cr * wz) / cp])


def quat_from_rotvec(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (4,) of the rotation by angle ``|r|`` [rad] about ``r / |r|``."""
    r = np.asarray(r, dtype=float)
    a = float(np.linalg.norm(r))
    if a == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    v = math.sin(a / 2) * r / a
    return np.array([math.cos(a / 2), v[0], v[1], v[2]])


def quat_exp(r: np.ndarray) -> np.ndarray:
    """Quaternion (4,) ``exp(r / 2)`` of rotation vector ``r`` (3,) [rad], rounded as the
    minimum-time study computes it (:func:`quat_from_rotvec` is the same rotation); below
    ``|r| = 1e-12`` the first-order ``(cos(|r| / 2), r / 2)``."""
    a = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    k = 0.5 if a < 1e-12 else math.sin(0.5 * a) / a
    return np.array([math.cos(0.5 * a), k * r[0], k * r[1], k * r[2]])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad] of unit quaternion ``q`` (4,), the shorter way round."""
    q = np.asarray(q, dtype=float)
    w, v = (q[0], q[1:]) if q[0] >= 0 else (-q[0], -q[1:])
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        return 2.0 * v
    return (2.0 * math.atan2(n, w) / n) * v


def rotvec_of(q: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad] of unit quaternion ``q`` (4,), the shorter way round, rounded
    as the minimum-time study computes it (:func:`quat_log` is the same rotation vector)."""
    q = q if q[0] >= 0 else -q
    n = float(np.linalg.norm(q[1:]))
    if n < 1e-12:
        return 2.0 * q[1:]
    return 2.0 * math.atan2(n, q[0]) * q[1:] / n


def rotation_angle(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """Angle [rad] in [0, pi] of the rotation ``q_a^-1 (x) q_b`` between two attitudes."""
    qa = np.asarray(q_a, dtype=float) / np.linalg.norm(q_a)
    qb = np.asarray(q_b, dtype=float) / np.linalg.norm(q_b)
    c = abs(float(np.dot(qa, qb)))  # scalar part of q_a^* q_b, either sign of the double cover
    return 2.0 * math.acos(min(c, 1.0))


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    """Angle between the body's z axis and the vertical [deg] of unit quaternions (..., 4),
    scalar first: ``R33 = 1 - 2 (x^2 + y^2)``."""
    r33 = 1.0 - 2.0 * (quat[..., 1] ** 2 + quat[..., 2] ** 2)
    return np.degrees(np.arccos(np.clip(r33, -1.0, 1.0)))


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[v]x`` (3, 3) of ``v`` (3,): ``skew(v) @ w = v x w``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
