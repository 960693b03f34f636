"""Error coordinates of a body state relative to a trim orbit, in the heading frame.

The dynamics are invariant to yaw and to horizontal translation, so a linear model found at yaw
zero holds at any heading once position and velocity are expressed in the heading frame
(rotated by ``-yaw``).  The 12 error coordinates are::

    [p_h (3), v_h - v* (3), [rotvec(q*^-1 q_h)_x, rotvec(q*^-1 q_h)_y, wrap(yaw)] (3),
     omega_b - omega* (3)]

with ``q_h = Rz(-yaw) q`` and ``yaw`` the ZYX yaw of ``q``.  Written as ``njit`` functions so that
the compiled batch simulator can run the controllers.
"""

from __future__ import annotations

import math

import numpy as np

from mfi.jit import njit
from mfi.rotations import quat_mul, yaw_of
from mfi.slots import N_STATE, OMEGA, OMEGA0, POS, POS0, QUAT, QUAT0, VEL, VEL0

__all__ = ["ERROR_SIZE", "state_error", "state_from_error"]

ERROR_SIZE = 12


@njit(cache=True)
def state_error(x, xs, e):
    """Write the 12 error coordinates of state ``x`` about trim ``xs`` (13,) into ``e``."""
    yaw = yaw_of(x[6], x[7], x[8], x[9])
    c, s = math.cos(yaw), math.sin(yaw)
    # position and velocity in the heading frame
    px, py, pz = x[POS0], x[POS0 + 1], x[POS0 + 2]
    vx, vy, vz = x[VEL0], x[VEL0 + 1], x[VEL0 + 2]
    e[0] = c * px + s * py
    e[1] = -s * px + c * py
    e[2] = pz
    e[3] = c * vx + s * vy - xs[VEL0]
    e[4] = -s * vx + c * vy - xs[VEL0 + 1]
    e[5] = vz - xs[VEL0 + 2]
    ch, sh = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    h0, h1, h2, h3 = quat_mul(ch, 0.0, 0.0, -sh, x[6], x[7], x[8], x[9])
    d0, d1, d2, d3 = quat_mul(xs[6], -xs[7], -xs[8], -xs[9], h0, h1, h2, h3)
    if d0 < 0.0:
        d0, d1, d2, d3 = -d0, -d1, -d2, -d3
    vn = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
    k = 2.0 * math.atan2(vn, d0) / vn if vn > 1e-12 else 2.0
    e[6] = k * d1
    e[7] = k * d2
    e[8] = yaw  # atan2 already gives (-pi, pi]
    for i in range(3):
        e[9 + i] = x[OMEGA0 + i] - xs[OMEGA0 + i]


def _compose(e, xs):
    yaw = e[8]
    rv = np.array([e[6], e[7], 0.0])
    ang = np.linalg.norm(rv)
    dq = np.r_[math.cos(ang / 2), np.sin(ang / 2) * rv / ang] if ang > 0 else np.r_[1.0, 0, 0, 0]
    qh = np.array(quat_mul(*xs[6:10], *dq))
    return np.array(quat_mul(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2), *qh))


def state_from_error(e: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """Inverse of :func:`state_error`: the state (13,) with error coordinates ``e`` (12,).

    The attitude ``Rz(yaw) q* exp(rotvec)`` is corrected by fixed-point iteration so that the
    ZYX yaw extracted again equals ``e[8]`` (they differ at second order otherwise).
    """
    e = np.asarray(e, dtype=float)
    target = e[6:9].copy()
    trial = e.copy()
    back = np.empty(ERROR_SIZE)
    x = np.empty(N_STATE)
    for _ in range(50):
        x[QUAT] = _compose(trial, xs)
        state_error(np.r_[np.zeros(QUAT0), x[QUAT], np.zeros(N_STATE - OMEGA0)], xs, back)
        miss = target - back[6:9]
        if np.abs(miss).max() < 1e-15:
            break
        trial[6:9] += miss
    yaw = e[8]
    c, s = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    x[POS] = Rz @ e[0:3]
    x[VEL] = Rz @ (e[3:6] + xs[VEL])
    x[OMEGA] = e[9:12] + xs[OMEGA]
    return x
