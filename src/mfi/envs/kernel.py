"""The compiled environment step: one wingbeat of the flight loop, the observation and reward.

:func:`step_flight` is what one environment step computes; :func:`batch_step` runs it for all
flights of the vector environment in parallel (numba ``prange``).  Both call
:func:`mfi.sim.kernel.wingbeat_kernel`, the same wingbeat the flight loop integrates, so an
episode reproduces ``simulate`` under the same parameters.

Reward of a wingbeat that stays in the envelope, from the error coordinates ``e`` after it
(``docs/rl.md`` says why)::

    r = W_P exp(-|e_p| / S_P) + W_A exp(-|e_att| / S_A) + W_V exp(-|e_v| / S_V)
        + W_W exp(-|e_w| / S_W) + W_BONUS [|e_p| <= 2 mm and max|e_att_i| <= 3 deg]

and ``-termination_penalty`` for the wingbeat that leaves it.
"""

from __future__ import annotations

import math

import numpy as np

from mfi.control.errors import state_error
from mfi.jit import njit, prange
from mfi.recovery import RECOVERY_ATTITUDE_DEG, RECOVERY_POSITION_MM
from mfi.sim.kernel import wingbeat_kernel
from mfi.sim.status import FlightStatus, envelope_code, params_valid
from mfi.slots import N_STATE

__all__ = ["step_flight", "hover_reward", "batch_step", "batch_outcome", "single_step",
           "REWARD_WEIGHTS", "REWARD_SCALES"]

_INVALID = int(FlightStatus.INVALID_PARAMS)
# Reward weights (assumed: position first, as the recovery criterion; they sum to 1 without the
# bonus) and the scale of each error at which its term has fallen to 1/e (assumed: about the
# size of the errors the LQR leaves a few wingbeats into a recovery).
W_P, W_A, W_V, W_W, W_BONUS = 0.4, 0.3, 0.15, 0.15, 0.5
S_P, S_A, S_V, S_W = 0.01, 0.3, 0.1, 10.0  # m, rad, m/s, rad/s
REWARD_WEIGHTS = {"position": W_P, "attitude": W_A, "velocity": W_V, "rate": W_W,
                  "recovered_bonus": W_BONUS}
REWARD_SCALES = {"position_m": S_P, "attitude_rad": S_A, "velocity_mps": S_V, "rate_radps": S_W}
# the recovery tolerance of the hover experiments (mfi.recovery: 2 mm, 3 deg)
BONUS_POSITION_M = RECOVERY_POSITION_MM / 1000.0
BONUS_ATTITUDE_RAD = math.radians(RECOVERY_ATTITUDE_DEG)


@njit(cache=True)
def _norm3(e, i):
    return math.sqrt(e[i] ** 2 + e[i + 1] ** 2 + e[i + 2] ** 2)


@njit(cache=True)
def hover_reward(e, code, penalty):
    """Reward of a wingbeat ending with error ``e`` (12,) and status ``code`` (see module)."""
    if code != 0:
        return -penalty
    p, v, att, w = _norm3(e, 0), _norm3(e, 3), _norm3(e, 6), _norm3(e, 9)
    r = (W_P * math.exp(-p / S_P) + W_A * math.exp(-att / S_A) + W_V * math.exp(-v / S_V)
         + W_W * math.exp(-w / S_W))
    if p <= BONUS_POSITION_M and max(abs(e[6]), abs(e[7]), abs(e[8])) <= BONUS_ATTITUDE_RAD:
        r += W_BONUS
    return r


@njit(cache=True)
def step_flight(x, a, lo, hi, P, span, n, t_start, x_out, u, w_mean, scratch, k, xt):
    """One environment step: parameters from action ``a`` (4,), one wingbeat from ``x`` (13,).

    ``u = lo + (clip(a, -1, 1) + 1) (hi - lo) / 2``.  Fills ``x_out`` with the state after the
    wingbeat, or with ``x`` again when that state is outside the envelope or the parameters are
    invalid (the record convention: the last good state, never NaN), ``u`` (4,) with the
    parameters and ``w_mean`` (6,) with the mean wrench (zeros if not flown).  ``scratch``,
    ``k``, ``xt``: work arrays of :func:`wingbeat_kernel`.  Returns the status code.
    """
    for i in range(4):
        ai = a[i]
        if ai > 1.0:
            ai = 1.0
        elif ai < -1.0:
            ai = -1.0
        u[i] = lo[i] + 0.5 * (ai + 1.0) * (hi[i] - lo[i])
    code = 0
    if not params_valid(u):
        code = _INVALID
    else:
        imp = np.empty((0, 7))
        wind = np.empty((0, 3))
        wingbeat_kernel(x, u, P, span, n, t_start, 0.0, 1.0, wind, imp, 0, x_out, w_mean,
                        np.empty((0, N_STATE)), np.empty((0, 6)), scratch, k, xt)
        code = envelope_code(x_out)
    if code != 0:
        for i in range(N_STATE):
            x_out[i] = x[i]
        for i in range(6):
            w_mean[i] = 0.0
    return code


@njit(cache=True, parallel=True)
def batch_step(X, A, active, lo, hi, P, span, n, T, trim, penalty, X_out, U, W, E, code,
               reward):
    """:func:`step_flight` and :func:`hover_reward` for every flight ``b`` with ``active[b]``.

    ``X`` (B, 13), ``A`` (B, 4), ``P`` (B, N_PACKED), ``T`` (B,) wingbeat start times [s];
    fills ``X_out`` (B, 13), ``U`` (B, 4), ``W`` (B, 6), ``E`` (B, 12), ``code`` (B,) and
    ``reward`` (B,) of the active flights.
    """
    for b in prange(X.shape[0]):
        if not active[b]:
            continue
        scratch = np.empty((2, 3, 6))
        k = np.empty((4, N_STATE))
        xt = np.empty(N_STATE)
        c = step_flight(X[b], A[b], lo, hi, P[b], span, n, T[b], X_out[b], U[b], W[b],
                        scratch, k, xt)
        state_error(X_out[b], trim, E[b])
        code[b] = c
        reward[b] = hover_reward(E[b], c, penalty)


@njit(cache=True)
def batch_outcome(X, active, Xf, Wf, Uf, status, trim, penalty, X_out, U, W, E, code, reward):
    """:func:`batch_step`'s outputs from a wingbeat the lane kernel flew
    (:func:`mfi.sim.lanes.lanes_part` from ``X`` (B, 13) into ``Xf`` (B, 2, 13), ``Wf`` (B, 1,
    6), ``Uf`` (B, 1, 4) and ``status`` (B,)): the step's convention (the last good state and a
    zero wrench where the wingbeat ended the flight), its error and reward.  Serial: the work is
    small beside a parallel launch."""
    for b in range(X.shape[0]):
        if not active[b]:
            continue
        c = status[b]
        for i in range(4):
            U[b, i] = Uf[b, 0, i]
        for i in range(N_STATE):
            X_out[b, i] = Xf[b, 1, i] if c == 0 else X[b, i]
        for i in range(6):
            W[b, i] = Wf[b, 0, i] if c == 0 else 0.0
        state_error(X_out[b], trim, E[b])
        code[b] = c
        reward[b] = hover_reward(E[b], c, penalty)


@njit(cache=True)
def single_step(x, a, lo, hi, P, span, n, t_start, trim, penalty, x_out, u, w_mean, e):
    """One flight's step as :func:`batch_step` computes it; returns ``(code, reward)``."""
    scratch = np.empty((2, 3, 6))
    k = np.empty((4, N_STATE))
    xt = np.empty(N_STATE)
    c = step_flight(x, a, lo, hi, P, span, n, t_start, x_out, u, w_mean, scratch, k, xt)
    state_error(x_out, trim, e)
    return c, hover_reward(e, c, penalty)

