"""Simulation: the wingbeat as the unit of time, ``x_{k+1} = wingbeat(x_k, params_k)``.

Within a wingbeat the kinematic parameters ``(alpha_r, alpha_l, gamma, f)`` are held and the body
state is integrated with fixed-step classical RK4 (``Numerics.steps_per_wingbeat`` steps of
``T/n``), the quaternion renormalised after each step.  The step grid is aligned with the
wingbeat, so the kinematics restart exactly at stroke reversal.  The kernel also returns the mean
body wrench over the wingbeat, integrated with the RK4 stage weights (fourth order).

A flight that leaves the sane envelope (a non-finite state, ``|p| > 1 m`` or ``|v| > 10 m/s``)
stops there with a status; its record holds only the wingbeats before, never NaNs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from mfi.aero.kernels import state_wrench
from mfi.body import STATE_SIZE, body_derivative
from mfi.errors import MfiInputError
from mfi.model import Model

__all__ = ["FlightRecord", "wingbeat", "simulate", "simulate_batch", "envelope_status",
           "MAX_DISTANCE_M", "MAX_SPEED_MPS"]

MAX_DISTANCE_M = 1.0
MAX_SPEED_MPS = 10.0
# status codes of the kernels
OK, NONFINITE, TOO_FAR, TOO_FAST = 0, 1, 2, 3
STATUS_TEXT = {OK: "ok", NONFINITE: "diverged: non-finite state",
               TOO_FAR: f"diverged: more than {MAX_DISTANCE_M:g} m from the origin",
               TOO_FAST: f"diverged: faster than {MAX_SPEED_MPS:g} m/s"}


@njit(cache=True)
def wingbeat_kernel(x0, u, P, span, n, x_out, w_mean, rec_x, rec_w, scratch, k, xt):
    """Integrate one wingbeat.  All outputs and work arrays are preallocated.

    Parameters
    ----------
    x0 : (13,) start state.  u : (4,) parameters.  n : RK4 steps.
    x_out : (13,) end state.  w_mean : (6,) mean wrench over the wingbeat.
    rec_x, rec_w : (n + 1, 13), (n + 1, 6) within-wingbeat record, or (0, ...) for none.
    scratch : (2, 3, 6), k : (4, 13), xt : (13,) work arrays.
    """
    T = 1.0 / u[3]
    h = T / n
    record = rec_x.shape[0] > 0
    for i in range(13):
        x_out[i] = x0[i]
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for step in range(n):
        t = step * h
        for stage in range(4):
            if stage == 0:
                ts = t
                for i in range(13):
                    xt[i] = x_out[i]
            else:
                ts = t + (0.5 * h if stage < 3 else h)
                c = 0.5 * h if stage < 3 else h
                for i in range(13):
                    xt[i] = x_out[i] + c * k[stage - 1, i]
            w0, w1, w2, w3, w4, w5 = state_wrench(ts, xt, u, P, span, scratch)
            body_derivative(xt, w0, w1, w2, w3, w4, w5, P, k[stage])
            wt = 1.0 if (stage == 0 or stage == 3) else 2.0
            a0 += wt * w0
            a1 += wt * w1
            a2 += wt * w2
            a3 += wt * w3
            a4 += wt * w4
            a5 += wt * w5
            if record and stage == 0:
                for i in range(13):
                    rec_x[step, i] = xt[i]
                rec_w[step, 0], rec_w[step, 1], rec_w[step, 2] = w0, w1, w2
                rec_w[step, 3], rec_w[step, 4], rec_w[step, 5] = w3, w4, w5
        for i in range(13):
            x_out[i] += h / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
        qn = math.sqrt(x_out[6] ** 2 + x_out[7] ** 2 + x_out[8] ** 2 + x_out[9] ** 2)
        for i in range(6, 10):
            x_out[i] /= qn
    s = 1.0 / (6.0 * n)
    w_mean[0], w_mean[1], w_mean[2] = a0 * s, a1 * s, a2 * s
    w_mean[3], w_mean[4], w_mean[5] = a3 * s, a4 * s, a5 * s
    if record:
        for i in range(13):
            rec_x[n, i] = x_out[i]
        w = state_wrench(T, x_out, u, P, span, scratch)
        for i in range(6):
            rec_w[n, i] = w[i]


@njit(cache=True)
def envelope_code(x):
    """Kernel status code of a state: OK, NONFINITE, TOO_FAR or TOO_FAST."""
    for i in range(13):
        if not math.isfinite(x[i]):
            return 1
    if x[0] ** 2 + x[1] ** 2 + x[2] ** 2 > 1.0:
        return 2
    if x[3] ** 2 + x[4] ** 2 + x[5] ** 2 > 100.0:
        return 3
    return 0


def envelope_status(x: np.ndarray) -> str:
    """``"ok"`` or a one-line reason why state ``x`` (13,) is outside the sane envelope."""
    return STATUS_TEXT[int(envelope_code(np.asarray(x, dtype=float)))]


@njit(cache=True, parallel=True)
def _open_loop_batch(X0, U, P, span, n, X, W, nbeats, status):
    B, N = U.shape[0], U.shape[1]
    for b in prange(B):
        scratch = np.empty((2, 3, 6))
        k = np.empty((4, 13))
        xt = np.empty(13)
        empty_x = np.empty((0, 13))
        empty_w = np.empty((0, 6))
        X[b, 0] = X0[b]
        nbeats[b] = N
        status[b] = 0
        for j in range(N):
            wingbeat_kernel(X[b, j], U[b, j], P, span, n, X[b, j + 1], W[b, j], empty_x,
                            empty_w, scratch, k, xt)
            code = envelope_code(X[b, j + 1])
            if code != 0:
                status[b] = code
                nbeats[b] = j
                break


@dataclass(frozen=True)
class FlightRecord:
    """One flight, sampled at wingbeat boundaries.

    Attributes
    ----------
    t_s : array, shape (K + 1,)
        Time of each wingbeat boundary [s]; ``K`` wingbeats were completed.
    states : array, shape (K + 1, 13)
        State at the start of each wingbeat (row ``K`` is the final state).
    params : array, shape (K, 4)
        ``(alpha_r, alpha_l, gamma, f)`` applied during each wingbeat.
    mean_wrench_b : array, shape (K, 6)
        Mean body wrench ``(f_b [N], tau_b [N m])`` over each wingbeat.
    status : str
        ``"ok"`` or why the flight stopped early.
    t_fine_s, states_fine, wrench_fine : arrays or None
        With ``record_within=True``: shapes (K, n + 1), (K, n + 1, 13), (K, n + 1, 6), the
        state and wrench at every RK4 step boundary of each wingbeat.
    """

    t_s: np.ndarray
    states: np.ndarray
    params: np.ndarray
    mean_wrench_b: np.ndarray
    status: str = "ok"
    t_fine_s: np.ndarray | None = None
    states_fine: np.ndarray | None = None
    wrench_fine: np.ndarray | None = None

    @property
    def wingbeats(self) -> int:
        """Number of completed wingbeats ``K``."""
        return self.params.shape[0]


def wingbeat(model: Model, x: np.ndarray, params) -> tuple[np.ndarray, np.ndarray]:
    """One wingbeat: returns ``(x_next (13,), mean_wrench_b (6,))``."""
    u = _check_params(params)
    x_out, w = np.empty(STATE_SIZE), np.empty(6)
    wingbeat_kernel(np.asarray(x, dtype=float), u, model.packed, model.span,
                    model.numerics.steps_per_wingbeat, x_out, w, np.empty((0, 13)),
                    np.empty((0, 6)), np.empty((2, 3, 6)), np.empty((4, 13)), np.empty(13))
    return x_out, w


def _check_params(params) -> np.ndarray:
    u = np.asarray(params, dtype=float)
    if u.shape != (4,) or not np.all(np.isfinite(u)) or u[3] <= 0:
        raise MfiInputError(f"wing parameters must be 4 finite numbers (alpha_r, alpha_l, gamma, "
                            f"f > 0), got {params!r}")
    return u


def simulate(model: Model, x0: np.ndarray, schedule: np.ndarray | None = None, *,
             controller=None, n_wingbeats: int | None = None,
             record_within: bool = False, packed: np.ndarray | None = None) -> FlightRecord:
    """Simulate a flight, open loop from a parameter schedule or closed loop with a controller.

    Parameters
    ----------
    model : Model
    x0 : array, shape (13,)
        Initial state.
    schedule : array, shape (N, 4), optional
        Parameters ``(alpha_r, alpha_l, gamma, f)`` per wingbeat (open loop).
    controller : object, optional
        With ``init() -> c`` and ``update(x, c) -> (params (4,), c_next)`` (closed loop); the
        parameters are computed from the state at the start of each wingbeat.
    n_wingbeats : int, optional
        Number of wingbeats with a controller (defaults to ``len(schedule)``).
    record_within : bool
        Also record the state and wrench at every RK4 step.
    packed : array, optional
        Physics parameters to fly with instead of ``model.packed`` (a perturbed model, see
        :func:`mfi.batch.perturbed_packed`).

    Returns
    -------
    FlightRecord
    """
    if (schedule is None) == (controller is None):
        raise MfiInputError("give exactly one of schedule (open loop) or controller")
    if schedule is not None:
        schedule = np.asarray(schedule, dtype=float)
        if schedule.ndim != 2 or schedule.shape[1] != 4:
            raise MfiInputError("schedule must have shape (N, 4): alpha_r, alpha_l, gamma, f")
        for row in schedule:
            _check_params(row)
        n_wingbeats = schedule.shape[0]
    if n_wingbeats is None or n_wingbeats < 0:
        raise MfiInputError("n_wingbeats must be a non-negative integer")
    n = model.numerics.steps_per_wingbeat
    P = model.packed if packed is None else np.ascontiguousarray(packed, dtype=float)
    span = model.span
    X = np.empty((n_wingbeats + 1, STATE_SIZE))
    U = np.empty((n_wingbeats, 4))
    W = np.empty((n_wingbeats, 6))
    shape_fine = (n_wingbeats, n + 1) if record_within else (n_wingbeats, 0)
    Xf, Wf = np.empty((*shape_fine, 13)), np.empty((*shape_fine, 6))
    scratch, kw, xt = np.empty((2, 3, 6)), np.empty((4, 13)), np.empty(13)
    X[0] = x0
    status = envelope_status(X[0])
    c = controller.init() if controller is not None else None
    done = 0
    if status == "ok":
        for j in range(n_wingbeats):
            if controller is not None:
                u, c = controller.update(X[j], c)
                U[j] = u
                if not (np.all(np.isfinite(U[j])) and U[j, 3] > 0):
                    status = f"stopped: the controller gave invalid parameters {U[j].tolist()}"
                    break
            else:
                U[j] = schedule[j]
            wingbeat_kernel(X[j], U[j], P, span, n, X[j + 1], W[j], Xf[j], Wf[j], scratch, kw,
                            xt)
            status = envelope_status(X[j + 1])
            if status != "ok":
                break
            done = j + 1
    t = np.cumsum(np.concatenate([[0.0], 1.0 / U[:done, 3]]))
    fine = {}
    if record_within:
        tf = t[:done, None] + np.linspace(0.0, 1.0, n + 1)[None, :] / U[:done, 3:4]
        fine = {"t_fine_s": tf, "states_fine": Xf[:done], "wrench_fine": Wf[:done]}
    return FlightRecord(t_s=t, states=X[:done + 1].copy(), params=U[:done].copy(),
                        mean_wrench_b=W[:done].copy(), status=status, **fine)


@dataclass(frozen=True)
class BatchResult:
    """Open-loop batch of flights.

    Attributes
    ----------
    states : (B, N + 1, 13) states at wingbeat boundaries (rows past ``wingbeats[b]`` unfilled).
    mean_wrench_b : (B, N, 6) mean wrench per wingbeat.
    wingbeats : (B,) completed wingbeats per flight.
    status : list of str, one per flight.
    """

    states: np.ndarray
    mean_wrench_b: np.ndarray
    wingbeats: np.ndarray
    status: list[str]


def simulate_batch(model: Model, X0: np.ndarray, U: np.ndarray) -> BatchResult:
    """Simulate ``B`` open-loop flights in parallel over the cores.

    Parameters
    ----------
    X0 : array, shape (B, 13)
    U : array, shape (B, N, 4)
    """
    X0 = np.ascontiguousarray(X0, dtype=float)
    U = np.ascontiguousarray(U, dtype=float)
    if X0.ndim != 2 or U.ndim != 3 or U.shape[0] != X0.shape[0] or U.shape[2] != 4:
        raise MfiInputError("simulate_batch needs X0 of shape (B, 13) and U of shape (B, N, 4)")
    if not np.all(U[..., 3] > 0):
        raise MfiInputError("all frequencies in U[..., 3] must be positive")
    B, N = U.shape[:2]
    X = np.zeros((B, N + 1, STATE_SIZE))
    W = np.zeros((B, N, 6))
    nb = np.zeros(B, dtype=np.int64)
    st = np.zeros(B, dtype=np.int64)
    _open_loop_batch(X0, U, model.packed, model.span, model.numerics.steps_per_wingbeat, X, W,
                     nb, st)
    return BatchResult(states=X, mean_wrench_b=W, wingbeats=nb,
                       status=[STATUS_TEXT[int(s)] for s in st])
