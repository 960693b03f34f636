"""Wing kinematics of paper eq. 8 (with erratum E3): stroke and rotation angles of both wings.

Within wingbeat ``k`` of frequency ``f`` and ``omega = 2 pi f``, with ``t`` from the start of the
wingbeat (MODEL.md section 4)::

    phi(t)       = Phi cos(omega t)                                   (both wings)
    vartheta_i(t) = Upsilon_i [sin(omega t) - 0.2 alpha_i sin^2(omega t)],   i in {r, l}

The roll parameterisation maps ``gamma`` to the rotation amplitudes ``(Upsilon_r, Upsilon_l)``:

``"paper"`` (as printed, the default)
    ``Upsilon_r = pi/4 + pi/8 ramp(gamma)``, ``Upsilon_l = pi/4 + pi/8 ramp(-gamma)``.
``"antisymmetric"``
    ``Upsilon_r = pi/4 + pi/8 gamma``, ``Upsilon_l = pi/4 - pi/8 gamma``.

Parameters ``(alpha_r, alpha_l, gamma)`` lie in ``[-1, 1]`` and, with ``f``, are held over one
wingbeat.  Each wingbeat starts at stroke reversal (``phi = Phi``, ``vartheta = 0``), so the angles
are continuous across wingbeat boundaries.

The functions marked ``njit`` are used inside the compiled simulator; :func:`wing_angles` is the
array version for users and plots.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mfi.errors import MfiInputError

__all__ = ["ROLL_PARAMETERIZATIONS", "roll_id", "rotation_amplitudes", "wing_angles"]

#: Names of the roll parameterisations and their integer codes inside compiled kernels.
ROLL_PARAMETERIZATIONS = {"paper": 0, "antisymmetric": 1}


def roll_id(name: str) -> int:
    """Integer code of a roll parameterisation name, with a one-line error for unknown names."""
    try:
        return ROLL_PARAMETERIZATIONS[name]
    except KeyError:
        raise MfiInputError(f"unknown roll parameterization {name!r}; use one of "
                            f"{sorted(ROLL_PARAMETERIZATIONS)}") from None


@njit(cache=True)
def upsilon_pair(gamma, roll):
    """Rotation amplitudes ``(Upsilon_r, Upsilon_l)`` [rad] for ``gamma`` and roll code."""
    base = 0.25 * math.pi
    k = 0.125 * math.pi
    if roll == 0:
        return base + k * max(gamma, 0.0), base + k * max(-gamma, 0.0)
    return base + k * gamma, base - k * gamma


@njit(cache=True)
def angles(t, f, Phi, alpha, ups):
    """Stroke and rotation angle of one wing with analytic time derivatives.

    Parameters
    ----------
    t : float
        Time since the start of the wingbeat [s].
    f : float
        Wingbeat frequency [Hz].
    Phi : float
        Stroke amplitude [rad].
    alpha : float
        Flip-timing parameter of this wing [1].
    ups : float
        Rotation amplitude ``Upsilon`` of this wing [rad].

    Returns
    -------
    phi, dphi, ddphi, th, dth, ddth : float
        Stroke angle [rad], rate [rad/s], acceleration [rad/s^2]; rotation angle and its rates.
    """
    w = 2.0 * math.pi * f
    s = math.sin(w * t)
    c = math.cos(w * t)
    phi = Phi * c
    dphi = -Phi * w * s
    ddphi = -Phi * w * w * c
    th = ups * (s - 0.2 * alpha * s * s)
    dth = ups * w * c * (1.0 - 0.4 * alpha * s)
    ddth = ups * w * w * (-s + 0.4 * alpha * (s * s - c * c))
    return phi, dphi, ddphi, th, dth, ddth


def rotation_amplitudes(gamma: float, roll_parameterization: str = "paper") -> tuple[float, float]:
    """``(Upsilon_r, Upsilon_l)`` [rad] for a roll parameter ``gamma`` in ``[-1, 1]``."""
    return upsilon_pair(float(gamma), roll_id(roll_parameterization))


def wing_angles(t: np.ndarray, params: np.ndarray, stroke_amplitude: float,
                roll_parameterization: str = "paper") -> np.ndarray:
    """Angles of both wings over one wingbeat.

    Parameters
    ----------
    t : array, shape (T,)
        Times from the start of the wingbeat [s].
    params : array, shape (4,)
        ``(alpha_r, alpha_l, gamma, f)``; ``f`` in Hz.
    stroke_amplitude : float
        ``Phi`` [rad].
    roll_parameterization : str
        ``"paper"`` or ``"antisymmetric"``.

    Returns
    -------
    array, shape (T, 2, 6)
        For the right (index 0) and left (index 1) wing: ``phi, dphi, ddphi, vartheta,
        dvartheta, ddvartheta`` in rad, rad/s, rad/s^2.
    """
    a_r, a_l, gamma, f = (float(x) for x in params)
    ups = rotation_amplitudes(gamma, roll_parameterization)
    out = np.empty((len(t), 2, 6))
    for i, ti in enumerate(np.asarray(t, dtype=float)):
        out[i, 0] = angles(ti, f, stroke_amplitude, a_r, ups[0])
        out[i, 1] = angles(ti, f, stroke_amplitude, a_l, ups[1])
    return out
