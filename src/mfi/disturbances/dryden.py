"""Dryden turbulence: a seeded, stationary random wind with the military-standard spectra.

:class:`DrydenTurbulence` adds to the air velocity in W (x and y horizontal, z up) three
independent Gaussian processes of standard deviations ``sigma`` [m/s] and scale lengths ``L``
[m]: the longitudinal component along x, the lateral along y and the vertical along z. Taylor's
frozen-field hypothesis turns the spatial spectra of the standards (spatial frequency
``Omega`` [rad/m]) into temporal ones (``omega = Omega V`` [rad/s]) with the speed ``V`` [m/s] at
which the field passes the vehicle: the airspeed of an aircraft, the mean wind speed for a
hovering insect (so put that mean wind along x, e.g. ``SteadyWind((V, 0, 0)) +
DrydenTurbulence(..., V=V)``). The one-sided spectra over ``omega`` in ``[0, inf)``, each of
integral ``sigma**2``, are (MIL-F-8785C form)::

    Phi_u(omega) = sigma_u**2 (2 L_u / (pi V)) / (1 + (L_u omega / V)**2)
    Phi_v(omega) = sigma_v**2 (L_v / (pi V)) (1 + 3 (L_v omega / V)**2)
                   / (1 + (L_v omega / V)**2)**2

and ``Phi_w`` as ``Phi_v`` with ``sigma_w``, ``L_w``. MIL-HDBK-1797 writes the lateral and vertical
spectra as ``sigma**2 (2 L / (pi V)) (1 + 12 (L omega / V)**2) / (1 + 4 (L omega / V)**2)**2``:
the same spectrum with a scale length half as long (its low-altitude ``L_v``, ``L_w`` are halved
to match); :meth:`DrydenTurbulence.from_mil_hdbk_1797` takes lengths in that convention. The
standards' scale lengths and intensities as functions of altitude (in feet, from the wind speed
at 20 ft) are for aircraft; an insect-scale user gives ``sigma`` and ``L`` directly.

Generation. Each spectrum is ``|H(i omega)|**2`` for the shaping filters::

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + L_u s / V)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v s / V) / (1 + L_v s / V)**2

driven by white noise of one-sided spectrum 1 per rad/s, i.e. of intensity ``pi``:
``E[eta(t) eta(t')] = pi delta(t - t')``. The filters are realised as state-space systems
``x' = A x + B eta`` (one state for u; for v and w two first-order lags in cascade) and sampled
exactly on the grid of step ``dt``: ``x[k+1] = Ad x[k] + w[k]`` with ``Ad = exp(A dt)`` and ``w[k]``
Gaussian of covariance ``Qd = int_0^dt exp(A s) B pi B^T exp(A^T s) ds`` (Van Loan), which is
the white noise's ``1/sqrt(dt)`` scaling done exactly. The first state is drawn from the
stationary covariance ``P`` (``A P + P A^T + pi B B^T = 0``), so there is no transient, and
``Qd = P - Ad P Ad^T`` keeps it stationary: the samples are those of the continuous process, of
standard deviation ``sigma`` for any ``dt``.

Determinism. The seed (an int, or a ``numpy.random.Generator`` from which one number is drawn at
construction) fixes the realisation: :meth:`DrydenTurbulence.velocity_w` regenerates it from
the seed at every call, so the same times give the same values. It needs a uniform grid (the
flight loop samples a time-only wind once per flight on one) and depends on the grid's step and
number of samples, not on its start: ``t_s[k]`` gets sample ``k`` of the realisation for that
step. A longer grid with the same step extends the shorter one (same first samples).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mfi.disturbances.wind import WindBase
from mfi.errors import MfiInputError

__all__ = ["DrydenTurbulence", "dryden_psd", "WHITE_NOISE_INTENSITY"]

#: Intensity of the white noise that drives the shaping filters: one-sided spectrum 1 per rad/s.
WHITE_NOISE_INTENSITY = np.pi

_SQRT3 = float(np.sqrt(3.0))


def dryden_psd(omega, sigma, L, V) -> np.ndarray:
    """One-sided spectra (K, 3) [(m/s)^2 / (rad/s)] of u, v, w at angular frequencies ``omega``.

    ``sigma`` [m/s] and ``L`` [m] are (3,) or one number; ``V`` [m/s] the advection speed.
    """
    w = np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
    s2 = np.broadcast_to(np.asarray(sigma, dtype=float), (3,)) ** 2
    lv = np.broadcast_to(np.asarray(L, dtype=float), (3,)) / float(V)
    x2 = (lv * w) ** 2
    out = s2 * lv / np.pi * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2
    out[:, 0] = s2[0] * 2.0 * lv[0] / np.pi / (1.0 + x2[:, 0])
    return out


def _three(name: str, value, *, positive: bool) -> tuple[float, float, float]:
    try:
        v = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    except (TypeError, ValueError):
        v = np.full(3, np.nan)
    if not np.all(np.isfinite(v)) or np.any(v < 0) or (positive and np.any(v == 0)):
        need = "positive" if positive else "non-negative"
        raise MfiInputError(f"Dryden turbulence needs {name} as one {need} finite number or 3 of "
                            f"them (u, v, w), got {value!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def _seed_entropy(seed) -> int:
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63 - 1))
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool) and seed >= 0:
        return int(seed)
    raise MfiInputError(f"Dryden turbulence needs an explicit seed: a non-negative int or a "
                        f"numpy.random.Generator, got {seed!r}")


def _filter(axis: int, sigma: float, tau: float):
    """Continuous realisation (A, B, C) of the shaping filter, ``tau = L / V`` [s]."""
    if axis == 0:
        k = sigma * np.sqrt(2.0 * tau / np.pi)
        return np.array([[-1.0 / tau]]), np.array([[1.0 / tau]]), np.array([k])
    # two equal first-order lags in cascade: x1' = (eta - x1)/tau, x2' = (x1 - x2)/tau, and
    # y = k (x2 + sqrt(3) tau x2') = k (sqrt(3) x1 + (1 - sqrt(3)) x2)
    k = sigma * np.sqrt(tau / np.pi)
    a = np.array([[-1.0, 0.0], [1.0, -1.0]]) / tau
    return a, np.array([[1.0 / tau], [0.0]]), k * np.array([_SQRT3, 1.0 - _SQRT3])


def _discrete(a: np.ndarray, b: np.ndarray, tau: float, dt: float):
    """Exact sampling: ``Ad``, the noise factor ``G`` (``G G^T = Qd``) and the factor of ``P``."""
    from scipy.linalg import expm, solve_continuous_lyapunov  # lazy: start-up time

    n = len(a)
    q = WHITE_NOISE_INTENSITY * (b @ b.T)
    p = solve_continuous_lyapunov(a, -q)
    p = 0.5 * (p + p.T)
    h = dt / tau
    if n == 1:
        ad = np.array([[np.exp(-h)]])
    else:
        ad = np.exp(-h) * np.array([[1.0, 0.0], [h, 1.0]])
    if h <= 1.0:  # Van Loan: expm([[-A, Q], [0, A^T]] dt) = [[., Ad^-1 Qd], [0, Ad^T]]
        m = np.zeros((2 * n, 2 * n))
        m[:n, :n], m[:n, n:], m[n:, n:] = -a, q, a.T
        qd = ad @ expm(m * dt)[:n, n:]
    else:  # the samples are nearly independent: no cancellation in P - Ad P Ad^T
        qd = p - ad @ p @ ad.T
    qd = 0.5 * (qd + qd.T)

    def factor(s):
        lam, u = np.linalg.eigh(s)
        return u * np.sqrt(np.clip(lam, 0.0, None))

    return ad, factor(qd), factor(p)


def _recursion(ad: np.ndarray, x0: np.ndarray, w: np.ndarray) -> np.ndarray:
    """States (K, n) of ``x[k+1] = Ad x[k] + w[k]`` for lower-triangular ``Ad`` with equal
    diagonal (one first-order filter per state, fed by the states above it)."""
    from scipy.signal import lfilter  # lazy: start-up time

    p = ad[0, 0]
    xs = np.empty((len(w) + 1, len(x0)))
    for i in range(len(x0)):
        u = w[:, i] + xs[:-1, :i] @ ad[i, :i]
        xs[:, i] = lfilter([1.0], [1.0, -p], np.r_[x0[i], u])
    return xs


@dataclass(frozen=True)
class DrydenTurbulence(WindBase):
    """Dryden turbulence in W, seeded and stationary (module docstring).

    Attributes
    ----------
    sigma : float or (3,)
        Intensities ``sigma_u, sigma_v, sigma_w`` [m/s] along x, y, z; one number for all.
    L : float or (3,)
        Scale lengths ``L_u, L_v, L_w`` [m] (MIL-F-8785C convention); one number for all.
    V : float
        Speed [m/s] at which the frozen field passes the vehicle (the mean wind speed in hover),
        ``> 0``. The spectra's corners are at ``omega = V / L`` [rad/s].
    seed : int or numpy.random.Generator
        Fixes the realisation (a Generator is drawn from once, here).
    """

    sigma: tuple[float, float, float] | float
    L: tuple[float, float, float] | float
    V: float
    seed: int | np.random.Generator
    _entropy: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sigma", _three("sigma [m/s]", self.sigma, positive=False))
        object.__setattr__(self, "L", _three("scale lengths L [m]", self.L, positive=True))
        try:
            v = float(self.V)
        except (TypeError, ValueError):
            v = float("nan")
        if not (np.isfinite(v) and v > 0):
            raise MfiInputError(f"Dryden turbulence needs a positive finite advection speed V "
                                f"[m/s] (the mean wind speed in hover), got {self.V!r}")
        object.__setattr__(self, "V", v)
        object.__setattr__(self, "_entropy", _seed_entropy(self.seed))

    @classmethod
    def from_mil_hdbk_1797(cls, sigma, L, V, seed) -> DrydenTurbulence:
        """Scale lengths in the MIL-HDBK-1797 convention (``L_v``, ``L_w`` half as long)."""
        lu, lv, lw = _three("scale lengths L [m]", L, positive=True)
        return cls(sigma, (lu, 2.0 * lv, 2.0 * lw), V, seed)

    @property
    def corner_rad_s(self) -> np.ndarray:
        """Corner angular frequencies ``V / L`` (3,) [rad/s]."""
        return self.V / np.asarray(self.L)

    def psd(self, omega) -> np.ndarray:
        """One-sided spectra (K, 3) [(m/s)^2 / (rad/s)] at angular frequencies ``omega``."""
        return dryden_psd(omega, self.sigma, self.L, self.V)

    def series(self, n: int, dt_s: float) -> np.ndarray:
        """The realisation (n, 3) [m/s] at times ``k dt_s``, k = 0 .. n-1."""
        n = int(n)
        if n < 0 or not (np.isfinite(dt_s) and dt_s > 0):
            raise MfiInputError(f"Dryden turbulence needs n >= 0 samples and a positive step, "
                                f"got n={n}, dt={dt_s!r} s")
        out = np.zeros((n, 3))
        if n == 0:
            return out
        for i in range(3):
            rng = np.random.default_rng(np.random.SeedSequence(self._entropy, spawn_key=(i,)))
            tau = self.L[i] / self.V
            a, b, c = _filter(i, self.sigma[i], tau)
            ad, g, p_half = _discrete(a, b, tau, float(dt_s))
            x0 = p_half @ rng.standard_normal(len(a))
            w = rng.standard_normal((n - 1, len(a))) @ g.T
            out[:, i] = _recursion(ad, x0, w) @ c
        return out

    def velocity_w(self, t_s: np.ndarray, p_w: np.ndarray) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise MfiInputError("Dryden turbulence needs finite times t_s of shape (K,)")
        if len(t) < 2:
            return self.series(len(t), 1.0)
        dt = (t[-1] - t[0]) / (len(t) - 1)
        steps = np.diff(t)
        if not dt > 0 or np.max(np.abs(steps - dt)) > 1e-6 * dt:
            raise MfiInputError(f"Dryden turbulence needs a uniform, increasing time grid t_s; "
                                f"got steps from {steps.min():.6g} to {steps.max():.6g} s")
        return self.series(len(t), dt)
