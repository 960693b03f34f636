"""Rigid-body dynamics of the insect body and attitude conversions (docs/spec.md section 1).

State vector ``x``, shape (13,)::

    x[0:3]   p      position of the centre of mass in W [m]
    x[3:6]   v      velocity in W [m/s]
    x[6:10]  q      unit quaternion, body to world, scalar first (w, x, y, z)
    x[10:13] omega_b  angular velocity in B [rad/s]

Equations (paper eq. 1 in body rates)::

    p' = v,   m v' = R_WB f_b - m g e_z,   I omega_b' = tau_b - omega_b x (I omega_b),
    q' = 1/2 q (x) (0, omega_b)

Euler angles are ZYX (``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``), derived for control and output only.
The quaternion and Euler conversions live in :mod:`mfi.rotations` (re-exported here); the state's
blocks are named in :mod:`mfi.slots` (``x[QUAT]`` is ``x[6:10]``).
"""

from __future__ import annotations

import numpy as np

from mfi.jit import njit
from mfi.rotations import (  # re-exported: the attitude conversions of the public API
    cross,
    euler_from_quat,
    quat_from_euler,
    rotate,
    rotation_matrix,
)
from mfi.slots import (
    I_G,
    I_IXX,
    I_IYY,
    I_IZZ,
    I_MASS,
    N_STATE,
    OMEGA,
    OMEGA0,
    POS,
    POS0,
    QUAT,
    QUAT0,
    VEL,
    VEL0,
)

__all__ = ["STATE_SIZE", "hover_state", "euler_from_quat", "quat_from_euler", "rotation_matrix",
           "rigid_body_derivative", "interpolate_state"]

STATE_SIZE = N_STATE


@njit(cache=True)
def body_derivative(x, f0, f1, f2, t0, t1, t2, P, dx):
    """Write ``dx/dt`` of the rigid body under body-frame wrench ``(f_b, tau_b)`` into ``dx``.

    ``P`` is :attr:`mfi.model.Model.packed`.
    """
    m, Ixx, Iyy, Izz, g = P[I_MASS], P[I_IXX], P[I_IYY], P[I_IZZ], P[I_G]
    qw, qx, qy, qz = x[QUAT0], x[QUAT0 + 1], x[QUAT0 + 2], x[QUAT0 + 3]
    wx, wy, wz = x[OMEGA0], x[OMEGA0 + 1], x[OMEGA0 + 2]
    a0, a1, a2 = rotate(qw, qx, qy, qz, f0, f1, f2)
    dx[POS0], dx[POS0 + 1], dx[POS0 + 2] = x[VEL0], x[VEL0 + 1], x[VEL0 + 2]
    dx[VEL0], dx[VEL0 + 1], dx[VEL0 + 2] = a0 / m, a1 / m, a2 / m - g
    dx[QUAT0] = -0.5 * (qx * wx + qy * wy + qz * wz)
    dx[QUAT0 + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[QUAT0 + 2] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dx[QUAT0 + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    # I w' = tau - w x (I w)
    g0, g1, g2 = cross(wx, wy, wz, Ixx * wx, Iyy * wy, Izz * wz)
    dx[OMEGA0] = (t0 - g0) / Ixx
    dx[OMEGA0 + 1] = (t1 - g1) / Iyy
    dx[OMEGA0 + 2] = (t2 - g2) / Izz


def rigid_body_derivative(x: np.ndarray, wrench_b: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """``dx/dt`` for state ``x`` (13,) under body wrench ``(f_b, tau_b)`` (6,); returns (13,)."""
    dx = np.empty(STATE_SIZE)
    w = np.asarray(wrench_b, dtype=float)
    body_derivative(np.asarray(x, dtype=float), *w, packed, dx)
    return dx


def hover_state(position_m=(0.0, 0.0, 0.0), attitude_rad=(0.0, 0.0, 0.0),
                velocity_mps=(0.0, 0.0, 0.0), omega_b_radps=(0.0, 0.0, 0.0)) -> np.ndarray:
    """State vector (13,) from position, ZYX attitude ``(roll, pitch, yaw)``, velocity, rates."""
    x = np.zeros(STATE_SIZE)
    x[POS] = position_m
    x[VEL] = velocity_mps
    x[QUAT] = quat_from_euler(*attitude_rad)
    x[OMEGA] = omega_b_radps
    return x


def interpolate_state(x0: np.ndarray, x1: np.ndarray, w: float) -> np.ndarray:
    """``(1 - w) x0 + w x1`` for states (13,), the quaternion renormalised; ``x0`` (a copy)
    itself at ``w = 0`` and ``x1`` at ``w = 1``."""
    if w == 0.0:
        return np.array(x0, dtype=float)
    if w == 1.0:
        return np.array(x1, dtype=float)
    x = x0 + w * (x1 - x0)
    x[QUAT] /= np.linalg.norm(x[QUAT])
    return x
