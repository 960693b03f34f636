"""Wingbeat averages of the aerodynamic wrench with the body held at a fixed velocity.

The mean wrench over one wingbeat of a body moving at constant ``v_b``, ``omega_b`` (at rest by
default) is a periodic time average, computed by the midpoint rule on ``n_time`` points; for a
periodic integrand this rule converges fast (kinks of the force coefficients limit it to about
second order, see ``tests/test_averaging.py``).  ``mean_wrench_batch`` runs in parallel over
parameter sets.

References
----------
Paper section 4 (eq. 5 with erratum E2: the mean is ``1/T int u``) and eq. 11.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mfi.aero.kernels import wing_wrench
from mfi.errors import MfiInputError
from mfi.jit import njit, prange
from mfi.model import Model

__all__ = ["DEFAULT_TIME_POINTS", "mean_wrench", "mean_wrench_batch", "LiftFit", "lift_fit"]

#: Time points of the wingbeat average: relative error about 1e-5 on the reference preset.
DEFAULT_TIME_POINTS = 512


@njit(cache=True)
def _mean_wrench(u, vb, wb, P, span, n_time, scratch, out):
    for i in range(6):
        out[i] = 0.0
    T = 1.0 / u[3]
    for j in range(n_time):
        t = (j + 0.5) * T / n_time
        wing_wrench(t, vb[0], vb[1], vb[2], wb[0], wb[1], wb[2], u, P, span, scratch)
        for a in range(2):
            for b in range(3):
                for i in range(6):
                    out[i] += scratch[a, b, i]
    for i in range(6):
        out[i] /= n_time


@njit(cache=True, parallel=True)
def _mean_wrench_batch(U, VB, WB, P, span, n_time, out):
    for b in prange(U.shape[0]):
        scratch = np.empty((2, 3, 6))
        _mean_wrench(U[b], VB[b], WB[b], P, span, n_time, scratch, out[b])


def mean_wrench_batch(model: Model, params: np.ndarray, v_b: np.ndarray | None = None,
                      omega_b: np.ndarray | None = None,
                      n_time: int = DEFAULT_TIME_POINTS) -> np.ndarray:
    """Mean body wrench over one wingbeat for many parameter sets, in parallel.

    Parameters
    ----------
    params : array, shape (B, 4)
        ``(alpha_r, alpha_l, gamma, f)`` per set.
    v_b, omega_b : array, shape (B, 3) or (3,), optional
        Body velocity relative to the air and body rate in B; zero (at rest) by default.
    n_time : int
        Midpoint-rule points per wingbeat.

    Returns
    -------
    array, shape (B, 6)
        Mean ``(f_b [N], tau_b [N m])``.
    """
    U = np.ascontiguousarray(params, dtype=float)
    if U.ndim != 2 or U.shape[1] != 4 or not np.all(U[:, 3] > 0):
        raise MfiInputError("params must have shape (B, 4) with positive frequencies")
    B = U.shape[0]
    VB = np.ascontiguousarray(np.broadcast_to(np.zeros(3) if v_b is None else v_b, (B, 3)))
    WB = np.ascontiguousarray(np.broadcast_to(np.zeros(3) if omega_b is None else omega_b,
                                              (B, 3)))
    out = np.empty((B, 6))
    _mean_wrench_batch(U, VB, WB, model.packed, model.span, int(n_time), out)
    return out


def mean_wrench(model: Model, params, v_b=None, omega_b=None,
                n_time: int = DEFAULT_TIME_POINTS) -> np.ndarray:
    """Mean body wrench (6,) over one wingbeat for one parameter set (4,)."""
    p = np.asarray(params, dtype=float)[None, :]
    vb = None if v_b is None else np.asarray(v_b, dtype=float)[None, :]
    wb = None if omega_b is None else np.asarray(omega_b, dtype=float)[None, :]
    return mean_wrench_batch(model, p, vb, wb, n_time)[0]


@dataclass(frozen=True)
class LiftFit:
    """Fit of mean lift at rest ``F_z = a f^2`` (paper eq. 11).

    Attributes
    ----------
    a : float
        Lift constant [N/Hz^2].
    f0_hz : float
        Hover frequency ``sqrt(m g / a)`` [Hz].
    frequencies_hz, lift_N : arrays, shape (K,)
        The samples fitted.
    max_relative_residual : float
        Largest ``|F_z - a f^2| / F_z`` over the samples.
    """

    a: float
    f0_hz: float
    frequencies_hz: np.ndarray
    lift_N: np.ndarray
    max_relative_residual: float


def lift_fit(model: Model, frequencies_hz=None, n_time: int = DEFAULT_TIME_POINTS) -> LiftFit:
    """Mean vertical body force at rest with zero parameters, fitted as ``a f^2``."""
    f = np.linspace(80.0, 180.0, 11) if frequencies_hz is None else np.asarray(frequencies_hz)
    U = np.zeros((len(f), 4))
    U[:, 3] = f
    Fz = mean_wrench_batch(model, U, n_time=n_time)[:, 2]
    a = float(np.sum(Fz * f ** 2) / np.sum(f ** 4))
    res = float(np.max(np.abs(Fz - a * f ** 2) / np.abs(Fz)))
    return LiftFit(a=a, f0_hz=float(np.sqrt(model.mass * model.g / a)), frequencies_hz=f,
                   lift_N=Fz, max_relative_residual=res)
