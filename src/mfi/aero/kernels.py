"""Compiled blade-element kernel: per-wing, per-term body wrench at one instant.

Conventions of MODEL.md sections 2-3.  Wing index 0 is the right wing (side sign ``s = -1``),
1 the left (``s = +1``); term index 0 translational (lift + drag), 1 rotational, 2 added mass.
Forces act on the rotation axis at ``h + r e_span``; torques are about the centre of mass, in B.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mfi.body import cross, rotate_inv
from mfi.kinematics import angles, upsilon_pair

__all__ = ["WING_NAMES", "TERM_NAMES", "wing_wrench", "wrench_terms"]

WING_NAMES = ("right", "left")
TERM_NAMES = ("translational", "rotational", "added_mass")

_DEG = math.pi / 180.0


@njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def wing_wrench(t, vb0, vb1, vb2, wb0, wb1, wb2, u, P, span, out):
    """Fill ``out`` (2, 3, 6) with the wrench ``(f_b, tau_b)`` of each wing and term.

    Parameters
    ----------
    t : float
        Time since the start of the wingbeat [s].
    vb0, vb1, vb2 : float
        Body velocity relative to the air, in B [m/s].
    wb0, wb1, wb2 : float
        Body angular velocity in B [rad/s].
    u : array, shape (4,)
        ``(alpha_r, alpha_l, gamma, f)``.
    P : array
        :attr:`mfi.model.Model.packed`.
    span : array, shape (3, M)
        :attr:`mfi.model.Model.span` (radius, chord, weight).
    out : array, shape (2, 3, 6)
        Overwritten.
    """
    rho, Phi, x0 = P[11], P[10], P[6]
    on_tr, on_rot, on_am = P[13], P[14], P[15]
    c_rot = math.pi * (0.75 - x0)
    ups_r, ups_l = upsilon_pair(u[2], int(P[16]))
    f = u[3]
    M = span.shape[1]
    for wing in range(2):
        if wing == 0:
            s, alpha, ups = -1.0, u[0], ups_r
        else:
            s, alpha, ups = 1.0, u[1], ups_l
        phi, dphi, ddphi, th, dth, ddth = angles(t, f, Phi, alpha, ups)
        sp, cp = math.sin(phi), math.cos(phi)
        st, ct = math.sin(th), math.cos(th)
        es0, es1, es2 = sp, s * cp, 0.0
        ef0, ef1 = cp, -s * sp
        # e_LE = cos(th) e_z - sin(th) e_phi; d e_LE / d th = -sin(th) e_z - cos(th) e_phi
        le0, le1, le2 = -st * ef0, -st * ef1, ct
        dl0, dl1, dl2 = -ct * ef0, -ct * ef1, -st
        n0, n1, n2 = cross(es0, es1, es2, le0, le1, le2)
        dle_n = dl0 * n0 + dl1 * n1 + dl2 * n2
        h0, h1, h2 = P[7], s * P[8], P[9]
        # added-mass normal acceleration: vdot_n = s (r (phi'' cos th - phi' th' sin th) + c/4 th'')
        am_a = ddphi * ct - dphi * dth * st
        # per-term wrench accumulators (f_b, tau_b) of this wing, kept in registers
        tr = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        ro = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        am = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for j in range(M):
            r, c, dr = span[0, j], span[1, j], span[2, j]
            x_0, x_1, x_2 = h0 + r * es0, h1 + r * es1, h2
            c0, c1, c2 = cross(wb0, wb1, wb2, x_0, x_1, x_2)
            ua0 = vb0 + c0 + r * dphi * ef0
            ua1 = vb1 + c1 + r * dphi * ef1
            ua2 = vb2 + c2
            ue = ua0 * es0 + ua1 * es1
            up0, up1, up2 = ua0 - ue * es0, ua1 - ue * es1, ua2
            uc = up0 * le0 + up1 * le1 + up2 * le2
            un = up0 * n0 + up1 * n1 + up2 * n2
            U = math.sqrt(up0 * up0 + up1 * up1 + up2 * up2)
            if U > 0.0:
                # alpha' = min(alpha, pi - alpha) with alpha = atan2(|u_n|, u_c)
                ap = math.atan2(abs(un), abs(uc))
                cl = 0.225 + 1.58 * math.sin(2.13 * ap - 7.20 * _DEG)
                cd = 1.92 - 1.55 * math.cos(2.04 * ap - 9.82 * _DEG)
                q = 0.5 * rho * U * c * dr * on_tr  # times U^2 / U: u_perp is not normalised
                sl = -_sign(un) * _sign(uc) * cl
                el0, el1, el2 = cross(es0, es1, es2, up0, up1, up2)
                tr = _add(tr, x_0, x_1, x_2, q * (sl * el0 - cd * up0),
                          q * (sl * el1 - cd * up1), q * (sl * el2 - cd * up2))
                # rotational force along n_F = -sign(u_n) n, pitch-up rate th' (de_LE/dth . n_F)
                sn = -_sign(un)
                k = c_rot * rho * c * c * U * dth * (dle_n * sn) * dr * sn * on_rot
                ro = _add(ro, x_0, x_1, x_2, k * n0, k * n1, k * n2)
            vdn = s * (r * am_a + 0.25 * c * ddth)
            k = -rho * 0.25 * math.pi * c * c * vdn * dr * on_am
            am = _add(am, x_0, x_1, x_2, k * n0, k * n1, k * n2)
        for i in range(6):
            out[wing, 0, i] = tr[i]
            out[wing, 1, i] = ro[i]
            out[wing, 2, i] = am[i]


@njit(cache=True, inline="always")
def _add(acc, x0, x1, x2, f0, f1, f2):
    """``acc + (f, x x f)`` for a 6-tuple wrench accumulator."""
    t0, t1, t2 = cross(x0, x1, x2, f0, f1, f2)
    return (acc[0] + f0, acc[1] + f1, acc[2] + f2, acc[3] + t0, acc[4] + t1, acc[5] + t2)


@njit(cache=True)
def state_wrench(t, x, u, P, span, scratch):
    """Total body wrench ``(f_b, tau_b)`` as a 6-tuple for state ``x`` (13,); uses ``scratch``."""
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    vb0, vb1, vb2 = rotate_inv(qw, qx, qy, qz, x[3] - P[17], x[4] - P[18], x[5] - P[19])
    wing_wrench(t, vb0, vb1, vb2, x[10], x[11], x[12], u, P, span, scratch)
    w0 = w1 = w2 = w3 = w4 = w5 = 0.0
    for i in range(2):
        for k in range(3):
            o = scratch[i, k]
            w0 += o[0]
            w1 += o[1]
            w2 += o[2]
            w3 += o[3]
            w4 += o[4]
            w5 += o[5]
    return w0, w1, w2, w3, w4, w5


def wrench_terms(t: float, x: np.ndarray, params: np.ndarray, model) -> np.ndarray:
    """Body wrench by wing and term at one instant.

    Parameters
    ----------
    t : float
        Time since the start of the wingbeat [s].
    x : array, shape (13,)
        Body state (see :mod:`mfi.body`).
    params : array, shape (4,)
        ``(alpha_r, alpha_l, gamma, f)``.
    model : mfi.model.Model

    Returns
    -------
    array, shape (2, 3, 6)
        ``[wing (right, left), term (translational, rotational, added_mass), (f_b [N], tau_b
        [N m])]``.  The sum over the first two axes is the total wrench.
    """
    out = np.zeros((2, 3, 6))
    state_wrench(float(t), np.asarray(x, dtype=float), np.asarray(params, dtype=float),
                 model.packed, model.span, out)
    return out
