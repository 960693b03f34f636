"""Paper eq. 8 (with erratum E3): the ``paper`` and ``antisymmetric`` families.

Within wingbeat ``k`` of frequency ``f`` and ``omega = 2 pi f``, with ``t`` from the start of the
wingbeat (``docs/spec.md`` section 4)::

    phi(t)        = Phi cos(omega t)                                   (both wings)
    vartheta_i(t) = Upsilon_i [sin(omega t) - 0.2 alpha_i sin^2(omega t)],   i in {r, l}

Parameters ``(alpha_r, alpha_l, gamma, f)``.  The roll parameterisation maps ``gamma`` to the
rotation amplitudes, about ``Upsilon_0`` (the preset's rotation amplitude, pi/4 in the paper):

``paper`` (as printed, the default)
    ``Upsilon_r = Upsilon_0 + pi/8 ramp(gamma)``, ``Upsilon_l = Upsilon_0 + pi/8 ramp(-gamma)``.
``antisymmetric``
    ``Upsilon_r = Upsilon_0 + pi/8 gamma``, ``Upsilon_l = Upsilon_0 - pi/8 gamma``.
``paper-liftmax``
    eq. 8 as printed (the ``ramp``), about the model's lift maximum: ``Upsilon_0 = Upsilon*``,
    the rotation amplitude of largest mean lift of the symmetric wingbeat
    (:func:`mfi.identify.lift_maximum`, cached by :func:`mfi.cache.lift_maximum`).  The paper
    picks ``pi/4`` because "lift is maximal at an angle of attack of 45 deg"; on this model the
    maximum lies higher, and about it ``gamma`` only lowers one wing's lift, so the roll map is
    odd and monotone.  It flies the ``paper`` wing (:func:`paper_wing`): only the packed
    ``Upsilon_0`` differs (:attr:`mfi.model.Model.nominal_rotation_amplitude`).

Each wingbeat starts at stroke reversal (``phi = Phi``, ``vartheta = 0``), so the angles are
continuous across wingbeat boundaries.
"""

from __future__ import annotations

import math

from mfi.jit import njit
from mfi.kinematics.family import Family
from mfi.slots import I_PHI, I_UPS0

__all__ = ["PAPER", "ANTISYMMETRIC", "PAPER_LIFTMAX", "angles", "upsilon_ramp",
           "upsilon_antisymmetric", "paper_wing", "antisymmetric_wing"]

_ALPHA = ("alpha_r", "alpha_l", "gamma", "f")
_UNITS = ("1", "1", "1", "Hz")
_K_ROLL = 0.125 * math.pi  # pi/8: the rotation amplitude gamma = 1 adds [rad]


@njit(cache=True)
def upsilon_ramp(gamma, base=0.25 * math.pi):
    """Rotation amplitudes ``(Upsilon_r, Upsilon_l)`` [rad] of eq. 8 as printed (``paper``)."""
    k = _K_ROLL
    return base + k * max(gamma, 0.0), base + k * max(-gamma, 0.0)


@njit(cache=True)
def upsilon_antisymmetric(gamma, base=0.25 * math.pi):
    """Rotation amplitudes ``(Upsilon_r, Upsilon_l)`` [rad] of the ``antisymmetric`` input."""
    k = _K_ROLL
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


@njit(cache=True)
def paper_wing(t, u, P, wing):
    """Angles (6 floats, as :func:`angles`) of wing 0 (right) or 1 (left), eq. 8 as printed."""
    ups_r, ups_l = upsilon_ramp(u[2], P[I_UPS0])
    if wing == 0:
        return angles(t, u[3], P[I_PHI], u[0], ups_r)
    return angles(t, u[3], P[I_PHI], u[1], ups_l)


@njit(cache=True)
def antisymmetric_wing(t, u, P, wing):
    """Angles (6 floats, as :func:`angles`) of wing 0 (right) or 1 (left), ``antisymmetric``."""
    ups_r, ups_l = upsilon_antisymmetric(u[2], P[I_UPS0])
    if wing == 0:
        return angles(t, u[3], P[I_PHI], u[0], ups_r)
    return angles(t, u[3], P[I_PHI], u[1], ups_l)


PAPER = Family("paper", _ALPHA, _UNITS, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0),
               "paper eq. 8: flip timing alpha_r, alpha_l (pitch, yaw), rotation amplitude "
               "gamma (roll), frequency f (lift)", wing=paper_wing, roll_map=upsilon_ramp,
               pitch_priority=True)
ANTISYMMETRIC = Family("antisymmetric", _ALPHA, _UNITS, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0),
                       "paper eq. 8 with gamma raising one wing's rotation amplitude and "
                       "lowering the other's (a monotone roll map)", wing=antisymmetric_wing,
                       roll_map=upsilon_antisymmetric, pitch_priority=True)
# the same wing as PAPER: the variant differs only in the packed Upsilon_0
PAPER_LIFTMAX = Family("paper-liftmax", _ALPHA, _UNITS, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0),
                       "paper eq. 8 about the model's lift maximum: nominal rotation amplitude "
                       "identified as the amplitude of largest mean lift", wing=paper_wing,
                       roll_map=upsilon_ramp, pitch_priority=True, lift_max_nominal=True)
