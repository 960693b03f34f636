"""Compiled closed-loop batch simulation: many flights under the LQR law, in parallel.

The whole flight -- wingbeat integration, envelope check and the controller update -- runs
inside one ``numba`` kernel, parallel over flights (``prange``).  Each flight may have its own
physics (a row of packed model parameters, e.g. mass and inertia off by a few percent) while
the controller is the one designed on the nominal model.  Flights are independent and
deterministic, so results do not depend on the number of threads or on how flights are split
into chunks.

Memory: the states at wingbeat boundaries, ``B (N + 1) 13`` float64 (10^4 flights of 200
wingbeats: 209 MB) plus ``B N 4`` parameters; nothing within a wingbeat is stored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numba import njit, prange

from mfi.body import STATE_SIZE
from mfi.control.errors import ERROR_SIZE
from mfi.control.lqr import N_INT, LQRController, lqr_update
from mfi.errors import MfiInputError
from mfi.model import Model
from mfi.sim import STATUS_TEXT, envelope_code, wingbeat_kernel

__all__ = ["ClosedLoopBatch", "simulate_batch_lqr", "perturbed_packed"]


@njit(cache=True)
def _one_flight(x0, P, span, n, K, xs, us, lo, hi, clip, X, U):
    """Fly one flight; fills ``X`` (N + 1, 13), ``U`` (N, 4); returns (wingbeats, status)."""
    N = U.shape[0]
    scratch = np.empty((2, 3, 6))
    k = np.empty((4, 13))
    xt = np.empty(13)
    e = np.empty(ERROR_SIZE)
    w = np.empty(6)
    c = np.zeros(N_INT)
    c_next = np.empty(N_INT)
    empty_x = np.empty((0, 13))
    empty_w = np.empty((0, 6))
    for i in range(13):
        X[0, i] = x0[i]
    code = envelope_code(X[0])
    if code != 0:
        return 0, code
    for j in range(N):
        lqr_update(X[j], c, K, xs, us, lo, hi, clip, U[j], c_next, e)
        for i in range(N_INT):
            c[i] = c_next[i]
        wingbeat_kernel(X[j], U[j], P, span, n, X[j + 1], w, empty_x, empty_w, scratch, k, xt)
        code = envelope_code(X[j + 1])
        if code != 0:
            return j, code
    return N, 0


@njit(cache=True, parallel=True)
def _lqr_batch(X0, P, span, n, K, xs, us, lo, hi, clip, X, U, nbeats, status):
    for b in prange(X0.shape[0]):
        nb, st = _one_flight(X0[b], P[b], span, n, K, xs, us, lo, hi, clip, X[b], U[b])
        nbeats[b] = nb
        status[b] = st


@dataclass(frozen=True)
class ClosedLoopBatch:
    """Closed-loop flights.

    Attributes
    ----------
    states : (B, N + 1, 13) states at wingbeat boundaries; rows past ``wingbeats[b]`` are
        copies of the last good state (never NaN-filled garbage: a diverged flight is cut at
        the last state inside the envelope).
    params : (B, N, 4) parameters applied per wingbeat (rows past ``wingbeats[b]`` zero).
    wingbeats : (B,) completed wingbeats.
    status : list of str.
    """

    states: np.ndarray
    params: np.ndarray
    wingbeats: np.ndarray
    status: list[str]


def perturbed_packed(model: Model, mass_scale: np.ndarray, inertia_scale: np.ndarray
                     ) -> np.ndarray:
    """Packed parameters (B, N_PACKED) with mass and principal inertia scaled per flight.

    ``mass_scale`` (B,), ``inertia_scale`` (B, 3).
    """
    P = np.tile(model.packed, (len(mass_scale), 1))
    P[:, 0] *= mass_scale
    P[:, 1:4] *= inertia_scale
    return P


def simulate_batch_lqr(model: Model, controller: LQRController, X0: np.ndarray,
                       n_wingbeats: int, packed: np.ndarray | None = None,
                       parallel: bool = True) -> ClosedLoopBatch:
    """Fly ``B`` closed-loop flights of ``n_wingbeats`` under ``controller``.

    Parameters
    ----------
    model : Model
        Physics (numerics, span quadrature, switches) of every flight.
    controller : LQRController
    X0 : array, shape (B, 13)
    n_wingbeats : int
    packed : array, shape (B, N_PACKED), optional
        Per-flight physics parameters (see :func:`perturbed_packed`); ``model.packed`` for all
        by default.
    parallel : bool
        Use all numba threads (``False``: one core).
    """
    X0 = np.ascontiguousarray(X0, dtype=float)
    if X0.ndim != 2 or X0.shape[1] != STATE_SIZE or n_wingbeats < 0:
        raise MfiInputError("simulate_batch_lqr needs X0 of shape (B, 13) and n_wingbeats >= 0")
    B = X0.shape[0]
    P = np.ascontiguousarray(np.tile(model.packed, (B, 1)) if packed is None else packed)
    X = np.zeros((B, n_wingbeats + 1, STATE_SIZE))
    U = np.zeros((B, n_wingbeats, 4))
    nb = np.zeros(B, dtype=np.int64)
    st = np.zeros(B, dtype=np.int64)
    c = controller
    threads = numba.get_num_threads()
    numba.set_num_threads(threads if parallel else 1)
    try:
        _lqr_batch(X0, P, model.span, model.numerics.steps_per_wingbeat,
                   np.ascontiguousarray(c.K), c.trim_state, c.trim_params, c.lo, c.hi, c.clip, X,
                   U, nb, st)
    finally:
        numba.set_num_threads(threads)
    for b in range(B):  # a flight cut short keeps its last good state, not the bad one
        X[b, nb[b] + 1:] = X[b, nb[b]]
    return ClosedLoopBatch(states=X, params=U, wingbeats=nb,
                           status=[STATUS_TEXT[int(s)] for s in st])
