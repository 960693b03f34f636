"""The paper's linear hover models S1-S4 (section 6), their ZOH discretisation and pole placement.

Continuous models about hover at ``f0`` (paper eq. 14 with erratum E1, ``z'' = 2 rho g u_z``)::

    S1: x1 = [x, theta, x', theta'],  x'' =  g (1 + rho dz) theta,  theta'' = u_theta / I_yy
    S2: x2 = [y, eta, y', eta'],      y'' = -g (1 + rho dz) eta,    eta''   = u_eta / I_xx
    S3: x3 = [psi, psi'],             psi'' = u_psi / I_zz
    S4: x4 = [z, z'],                 z''   = 2 rho g u_z

``u_theta, u_eta, u_psi`` are mean torques [N m]; ``u_z`` is the normalised frequency input of
eq. 13; ``dz in [-1, 1]`` is the unknown lift variation.  Discretised exactly with a zero-order
hold over ``T0 = 1/f0``; state feedback ``u = -K x`` by pole placement (eq. 15) through
``scipy.signal.place_poles``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["SisoModel", "PlaceResult", "paper_models", "discretize_zoh", "place",
           "DEFAULT_POLES_S"]

#: Continuous-time prototype poles [1/s], mapped to ``z = exp(s T0)``.  A first choice sized to
#: the actuator limits for the paper's initial condition (S1 -5, -6, -13, -15; S2 -6, -7, -20,
#: -24; S3 -20, -26) let the flight drift away even from hover: the torques it asked for were
#: smaller than the aerodynamic moments of body motion that S1-S4 neglect.  These poles are
#: three times faster in pitch and twice in roll and yaw (a sweep over the factors is in
#: docs/control.md); they saturate during the first wingbeats of the paper's scenario, and the
#: closed loop stays stable at both vertices dz = -1, +1 (tests/test_control.py).
DEFAULT_POLES_S = {
    "S1": (-15.0, -18.0, -39.0, -45.0),
    "S2": (-12.0, -14.0, -40.0, -48.0),
    "S3": (-40.0, -52.0),
    "S4": (-7.0, -9.0),
}


@dataclass(frozen=True)
class SisoModel:
    """A continuous single-input model ``x' = A x + b u`` with the names of its states."""

    name: str
    A: np.ndarray
    b: np.ndarray
    states: tuple[str, ...]


@dataclass(frozen=True)
class PlaceResult:
    """Pole placement: ``K`` (1, n) with ``eig(Ad - bd K) = poles``."""

    K: np.ndarray
    poles: np.ndarray


def paper_models(g: float, inertia: np.ndarray, rho: float, dz: float = 0.0
                 ) -> dict[str, SisoModel]:
    """The four SISO models of paper section 6 for gravity ``g``, inertia ``(Ixx, Iyy, Izz)``."""
    Ixx, Iyy, Izz = (float(v) for v in inertia)
    k = g * (1.0 + rho * dz)

    def chain(coupling, inertia_axis):
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        A[2, 1] = coupling
        return A, np.array([[0.0], [0.0], [0.0], [1.0 / inertia_axis]])

    A1, b1 = chain(k, Iyy)
    A2, b2 = chain(-k, Ixx)
    A3, b3 = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / Izz]])
    A4, b4 = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [2.0 * rho * g]])
    return {"S1": SisoModel("S1", A1, b1, ("x", "theta", "xdot", "thetadot")),
            "S2": SisoModel("S2", A2, b2, ("y", "eta", "ydot", "etadot")),
            "S3": SisoModel("S3", A3, b3, ("psi", "psidot")),
            "S4": SisoModel("S4", A4, b4, ("z", "zdot"))}


def discretize_zoh(A: np.ndarray, b: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: ``Ad = e^{AT}``, ``bd = int_0^T e^{As} ds b``.

    Computed as one matrix exponential of the augmented matrix ``[[A, b], [0, 0]] T``.
    """
    n, m = b.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * T
    M[:n, n:] = b * T
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n:]


def place(Ad: np.ndarray, bd: np.ndarray, poles) -> PlaceResult:
    """State feedback ``u = -K x`` placing the eigenvalues of ``Ad - bd K`` at ``poles``."""
    from scipy.signal import place_poles  # lazy: start-up time (scipy.signal takes ~1.3 s)

    res = place_poles(Ad, bd, np.asarray(poles))
    return PlaceResult(K=res.gain_matrix, poles=np.sort_complex(res.computed_poles))
