"""``mfi mintime``: the fastest recovery of the paper's scenario under the parameter limits.

Two numbers bracket the minimum recovery time (``docs/mintime.md``):

* an **achievable time** from trajectory optimisation on the full wingbeat map
  (:func:`solve_horizon`, :func:`min_time`): for a horizon ``N`` find parameters
  ``u_0 .. u_{N+H-1}`` in the family's box ``[lo, hi]`` (``H`` = ``HOLD_WINGBEATS``) whose
  flight from the start is inside the recovery tolerance at every wingbeat boundary from ``N`` to
  ``N + H`` and ends near the hover orbit, so that the LQR holds it afterwards.  Multiple
  shooting: the states at the boundaries are unknowns too, tied by the defects
  ``x_{k+1} - F(x_k, u_k)``; ``scipy.optimize.least_squares`` (trust-region reflective, bounded)
  drives defects and one-sided tolerance violations to zero, with the Jacobian of ``F`` by
  forward differences.  The smallest feasible ``N`` is searched by continuation from the
  LQR's flight (:func:`min_time`).  A local solver that finds no solution does not prove that
  none exists, so this ``N`` is an upper bound on the true minimum (it is flown: :func:`replay`
  checks it in the simulator, open loop).
* a **lower bound** from the authority (:func:`authority_bound`): rigid-body kinematics with the
  largest mean torques and force of the family at the top frequency (at rest), see the equations
  in ``docs/mintime.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares, minimize

from mfi.averaging import mean_wrench_batch
from mfi.body import hover_state
from mfi.control.errors import ERROR_SIZE, state_error
from mfi.controllers import STUDY_RUNS, build_controller
from mfi.experiments.hover import (
    HOLD_WINGBEATS,
    PAPER_ATTITUDE_DEG,
    PAPER_POSITION_MM,
    RECOVERY_ATTITUDE_DEG,
    RECOVERY_POSITION_MM,
    recovery_table,
    run_hover,
)
from mfi.identify import RHO_FREQUENCY
from mfi.io import claim_output, write_csv_atomic, write_json_atomic, write_text_atomic
from mfi.kinematics import family
from mfi.model import Model, Numerics
from mfi.rotations import euler_from_quat, quat_exp, quat_multiply, rotvec_of
from mfi.sim import simulate, wingbeat
from mfi.slots import N_STATE, OMEGA, POS, POS0, QUAT, VEL

__all__ = ["MinTimeProblem", "HorizonSolution", "solve_horizon", "min_time", "replay",
           "warm_start", "AuthorityBound", "authority_bound", "travel_time_s",
           "rotation_time_s", "position_time_s", "run_mintime", "write_mintime", "table_lines",
           "controller_rows", "COARSE"]

#: Scales of the shooting unknowns and of the defects: position [m], velocity [m/s], rotation
#: vector [rad], body rate [rad/s] (comparable sizes near the tolerance).
_S = np.r_[[1e-3] * 3, [1e-2] * 3, [1e-2] * 3, [1e-1] * 3]
#: Scales of the tolerance violations: 0.1 mm and 0.1 deg.
_POS_SCALE, _ANG_SCALE = 1e-4, math.radians(0.1)
#: Terminal ball about the hover orbit in error coordinates (position, velocity, tilt, yaw,
#: rates): small enough that the LQR holds the flight from there (checked by :func:`replay`).
_TERMINAL = np.r_[[0.5e-3] * 3, [0.02] * 3, [math.radians(1.0)] * 3, [1.0] * 3]
_FD_U = 1e-6   # forward-difference step in the scaled parameters
_FD_S = 1e-6   # and in the scaled states
#: Position and velocity of the body state, side by side (the shooting variables' first six).
_PV = slice(POS0, VEL.stop)


def _state(s):
    """Shooting variables (12,: p, v, rotation vector, omega_b) to the state (13,)."""
    x = np.empty(N_STATE)
    x[_PV], x[QUAT], x[OMEGA] = s[0:6], quat_exp(s[6:9]), s[9:12]
    return x


def _vars(x):
    s = np.empty(12)
    s[0:6], s[6:9], s[9:12] = x[_PV], rotvec_of(x[QUAT]), x[OMEGA]
    return s


@dataclass(frozen=True)
class MinTimeProblem:
    """A minimum-time recovery: start, family limits, hover orbit and the tolerance margin.

    Attributes
    ----------
    model : Model flying the family.  x0 : (13,) start.  lo, hi : (4,) parameter limits.
    trim_state : (13,) hover orbit at wingbeat boundaries.  trim_params : (4,).
    margin : fraction of the recovery tolerance (2 mm, 3 deg) the solution must stay within.
    hold : wingbeats the tolerance must hold (the recovery criterion's ``HOLD_WINGBEATS``).
    """

    model: Model
    x0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    trim_state: np.ndarray
    trim_params: np.ndarray
    margin: float = 0.9
    hold: int = HOLD_WINGBEATS

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    @property
    def half(self) -> np.ndarray:
        return 0.5 * (self.hi - self.lo)


@dataclass(frozen=True)
class HorizonSolution:
    """The feasibility solve of one horizon ``N`` (recovered at wingbeat ``N``).

    ``schedule`` (N + hold, 4) and ``states`` (N + hold + 1, 13) are the solver's; ``violation``
    the largest scaled residual (defect in units of ``_S``, tolerance in 0.1 mm / 0.1 deg);
    ``feasible`` when it is below ``tol``.
    """

    n: int
    feasible: bool
    schedule: np.ndarray
    states: np.ndarray
    violation: float
    nfev: int
    message: str = field(repr=False, default="")


def _tolerance_res(x, margin):
    p = float(np.linalg.norm(x[POS]))
    ang = np.abs(euler_from_quat(x[QUAT]))
    r_p = max(0.0, p - margin * RECOVERY_POSITION_MM * 1e-3) / _POS_SCALE
    r_a = np.maximum(0.0, ang - margin * math.radians(RECOVERY_ATTITUDE_DEG)) / _ANG_SCALE
    return np.r_[r_p, r_a]


def _terminal_res(x, trim_state):
    e = np.empty(ERROR_SIZE)
    state_error(x, trim_state, e)
    return np.maximum(0.0, np.abs(e) - _TERMINAL) / _S


def _defect(x_hat, s_next):
    x_next = _state(s_next)
    q_c = x_next[QUAT] * np.r_[1.0, -1.0, -1.0, -1.0]
    d = np.empty(12)
    d[0:6] = x_hat[_PV] - x_next[_PV]
    d[6:9] = rotvec_of(quat_multiply(q_c, x_hat[QUAT]))
    d[9:12] = x_hat[OMEGA] - x_next[OMEGA]
    return d / _S


class _Shooting:
    """Residuals and Jacobian of the multiple-shooting problem of one horizon."""

    def __init__(self, prob: MinTimeProblem, n: int):
        self.p, self.n, self.m = prob, n, n + prob.hold
        self.s0 = _vars(prob.x0)
        self.n_def = 12 * self.m
        self.n_tol = 4 * (self.m - n + 1)
        self.size = self.n_def + self.n_tol + 12

    def unpack(self, z):
        Z = z.reshape(self.m, 16)
        U = self.p.center + self.p.half * Z[:, 0:4]
        S = np.vstack([self.s0, Z[:, 4:16] * _S])
        return U, S

    def pack(self, U, X):
        Z = np.empty((self.m, 16))
        Z[:, 0:4] = (U - self.p.center) / self.p.half
        Z[:, 4:16] = np.array([_vars(x) for x in X[1:]]) / _S
        return Z.ravel()

    def _local(self, k, s_k, u_k, s_next):
        return _defect(wingbeat(self.p.model, _state(s_k), u_k)[0], s_next)

    def residual(self, z):
        U, S = self.unpack(z)
        r = np.empty(self.size)
        for k in range(self.m):
            r[12 * k:12 * k + 12] = self._local(k, S[k], U[k], S[k + 1])
        for j, k in enumerate(range(self.n, self.m + 1)):
            r[self.n_def + 4 * j:self.n_def + 4 * j + 4] = _tolerance_res(_state(S[k]),
                                                                           self.p.margin)
        r[self.n_def + self.n_tol:] = _terminal_res(_state(S[-1]), self.p.trim_state)
        return r

    def jacobian(self, z):
        U, S = self.unpack(z)
        J = np.zeros((self.size, 16 * self.m))
        for k in range(self.m):
            rows = slice(12 * k, 12 * k + 12)
            x_hat = wingbeat(self.p.model, _state(S[k]), U[k])[0]
            d0 = _defect(x_hat, S[k + 1])
            for i in range(4):  # parameters u_k
                du = np.zeros(4)
                du[i] = _FD_U * self.p.half[i]
                J[rows, 16 * k + i] = (self._local(k, S[k], U[k] + du, S[k + 1]) - d0) / _FD_U
            if k >= 1:  # the state s_k, a variable except at the start
                for i in range(12):
                    ds = np.zeros(12)
                    ds[i] = _FD_S * _S[i]
                    J[rows, 16 * (k - 1) + 4 + i] = (self._local(k, S[k] + ds, U[k], S[k + 1])
                                                     - d0) / _FD_S
            for i in range(12):  # s_{k+1}: no wingbeat needed
                ds = np.zeros(12)
                ds[i] = _FD_S * _S[i]
                J[rows, 16 * k + 4 + i] = (_defect(x_hat, S[k + 1] + ds) - d0) / _FD_S
        for j, k in enumerate(range(self.n, self.m + 1)):
            self._cheap(J, self.n_def + 4 * j, 4, k, S,
                        lambda x: _tolerance_res(x, self.p.margin))
        self._cheap(J, self.n_def + self.n_tol, 12, self.m, S,
                    lambda x: _terminal_res(x, self.p.trim_state))
        return J

    def _cheap(self, J, row, size, k, S, fun):
        r0 = fun(_state(S[k]))
        for i in range(12):
            ds = np.zeros(12)
            ds[i] = _FD_S * _S[i]
            J[row:row + size, 16 * (k - 1) + 4 + i] = (fun(_state(S[k] + ds)) - r0) / _FD_S


def warm_start(states: np.ndarray, params: np.ndarray, k_ref: int, n: int, m: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """A guess for horizon ``n`` (``m`` wingbeats) from a flight recovered at ``k_ref``.

    Boundary ``k <= n`` takes the flight's boundary ``round(k k_ref / n)`` (the approach
    compressed or stretched in time), later ones the flight's own hold after ``k_ref``.
    """
    K = len(params)
    idx = np.array([round(k * k_ref / n) if k <= n else k_ref + (k - n) for k in range(m + 1)])
    idx = np.minimum(idx, K)
    return states[idx].copy(), params[np.minimum(idx[:-1], K - 1)].copy()


def solve_horizon(prob: MinTimeProblem, n: int, guess: tuple[np.ndarray, np.ndarray],
                  tol: float = 1e-3, max_nfev: int = 60) -> HorizonSolution:
    """Feasibility solve for recovery at wingbeat ``n``; ``guess = (states, params)``.

    ``guess`` holds ``n + hold + 1`` states and ``n + hold`` parameter rows (:func:`warm_start`).
    """
    sh = _Shooting(prob, n)
    X, U = guess
    if n < 1 or len(U) != sh.m or len(X) != sh.m + 1:
        raise ValueError(f"horizon {n} needs {sh.m + 1} states and {sh.m} parameter rows")
    z0 = sh.pack(np.clip(U, prob.lo, prob.hi), X)
    lb = np.tile(np.r_[[-1.0] * 4, [-np.inf] * 12], sh.m)
    z0 = np.clip(z0, lb, -lb)  # rounding of the box's ends
    calls = [0]

    def residual(z):
        calls[0] += 1
        r = sh.residual(z)
        if np.abs(r).max() <= tol:  # any point this good solves the feasibility problem
            raise _Feasible(z, r)
        return r

    try:
        # exact trust-region steps (a dense SVD per iteration): on this problem they converge
        # in about half the evaluations of LSMR steps on the sparse Jacobian
        sol = least_squares(residual, z0, jac=sh.jacobian, bounds=(lb, -lb), method="trf",
                            tr_solver="exact", xtol=1e-12, ftol=1e-12, gtol=1e-12,
                            max_nfev=max_nfev)
        z, r, message = sol.x, sol.fun, str(sol.message)
    except _Feasible as done:
        z, r, message = done.z, done.r, "feasible point found"
    Uo, So = sh.unpack(z)
    viol = float(np.abs(r).max())
    return HorizonSolution(n=n, feasible=viol <= tol, schedule=Uo,
                           states=np.array([_state(s) for s in So]), violation=viol,
                           nfev=calls[0], message=message)


class _Feasible(Exception):
    """Raised from inside the solver to stop at the first feasible point."""

    def __init__(self, z, r):
        super().__init__("feasible")
        self.z, self.r = z.copy(), r.copy()


def replay(prob: MinTimeProblem, schedule: np.ndarray, controller=None,
           extra_wingbeats: int = 100) -> dict:
    """Fly a schedule open loop (``simulate``) and judge it by the recovery criterion.

    Returns ``open_loop_recovered_at`` (recovery of the open-loop flight of
    ``len(schedule)`` wingbeats, -1 if none) and, with a ``controller``, ``held_recovered_at``:
    the same flight continued by the controller for ``extra_wingbeats`` from its last state.
    """
    rec = simulate(prob.model, prob.x0, schedule=schedule)
    out = {"open_loop_recovered_at": int(recovery_table(rec.states[None],
                                                        np.array([rec.status.ok]))
                                          ["recovered_at"][0]),
           "open_loop_status": rec.status_detail}
    if controller is not None and rec.status.ok:
        tail = simulate(prob.model, rec.states[-1], controller=controller,
                        n_wingbeats=extra_wingbeats)
        X = np.vstack([rec.states, tail.states[1:]])
        ok = rec.status.ok and tail.status.ok
        out["held_recovered_at"] = int(recovery_table(X[None], np.array([ok]))
                                       ["recovered_at"][0])
    return out


def min_time(prob: MinTimeProblem, reference: tuple[np.ndarray, np.ndarray, int], n_lo: int,
             n_start: int, step: int = 3, progress=None, **solve_kw
             ) -> tuple[HorizonSolution | None, list]:
    """Smallest ``N > n_lo`` that :func:`solve_horizon` finds feasible, by continuation.

    ``reference = (states, params, recovered_at)`` of a flight (the LQR's) warm-starts the
    first horizon ``n_start``; each later horizon starts from the best solution so far,
    compressed in time (:func:`warm_start`), because a local solver converges from a nearby
    guess and not from a far one.  The horizon shrinks by ``step`` while solves succeed; after a
    failure the horizons between the failure and the best are tried one by one from the best.
    A horizon counts as feasible only if its schedule, flown open loop (:func:`replay`),
    recovers by wingbeat ``N``.
    ``n_start`` is raised by ``step`` until it is feasible (at most 400).  Returns the best
    solution and every solve's summary.
    """
    log, best = [], None
    ref = reference

    def attempt(n):
        nonlocal ref, best
        X, U, k = ref
        sol = solve_horizon(prob, n, warm_start(X, U, k, n, n + prob.hold), **solve_kw)
        # a horizon counts only if the schedule, flown open loop, recovers by wingbeat n
        flown = sol.feasible and 0 <= replay(prob, sol.schedule)["open_loop_recovered_at"] <= n
        log.append({"n": n, "feasible": bool(flown), "violation": sol.violation,
                    "nfev": sol.nfev})
        if progress:
            progress(log[-1])
        if flown and (best is None or n < best.n):
            best = sol
            ref = (sol.states, sol.schedule, n)
        return flown

    n = n_start
    while not attempt(n):
        n += step
        if n > 400:
            return None, log
    failed = n_lo
    while best.n - 1 > failed:
        n = max(best.n - step, failed + 1)
        if not attempt(n):
            failed = n
            while best.n - 1 > failed and attempt(best.n - 1):
                pass
            break
    return best, log


# --- the lower bound from the authority (docs/mintime.md, "The simple bound") ---------------


@dataclass(frozen=True)
class AuthorityBound:
    """Lower bound on the recovery time from the authority of a family.

    Attributes
    ----------
    torque_max_Nm : (3,) largest mean ``|tau_x|, |tau_y|, |tau_z|`` over the box at ``f_hi``.
    force_max_N : largest mean ``|f_b|`` over the box at ``f_hi``.
    alpha_max_radps2 : largest angular acceleration ``|I^-1 tau|`` over the torque box.
    gyro_coefficient : ``c`` with ``|I^-1 (omega x I omega)| <= c |omega|^2`` [1].
    rotation_rad : angle still to turn, start attitude to the edge of the tolerance.
    parts_s : dict of each part's time [s] (``rotation``, ``position``, ``altitude``).
    time_s : the largest part.  f_lo_hz : lowest frequency; ``wingbeats = ceil(time_s f_lo)``.
    """

    torque_max_Nm: np.ndarray
    force_max_N: float
    alpha_max_radps2: float
    gyro_coefficient: float
    rotation_rad: float
    parts_s: dict
    time_s: float
    f_lo_hz: float

    @property
    def wingbeats(self) -> int:
        """Fewest wingbeats: a wingbeat lasts at most ``1 / f_lo``."""
        return int(math.ceil(self.time_s * self.f_lo_hz - 1e-9))

    def to_json(self) -> dict:
        return {"torque_max_Nm": self.torque_max_Nm.tolist(), "force_max_N": self.force_max_N,
                "alpha_max_radps2": self.alpha_max_radps2,
                "gyro_coefficient": self.gyro_coefficient, "rotation_rad": self.rotation_rad,
                "parts_s": self.parts_s, "time_s": self.time_s, "f_lo_hz": self.f_lo_hz,
                "wingbeats": self.wingbeats}


def travel_time_s(d: float, a_acc: float, a_dec: float, v_end: float) -> float:
    """Least time [s] to cover ``d`` [m] from rest, arriving no faster than ``v_end`` [m/s].

    Bang-bang double integrator, ``|x''| <= a_acc`` accelerating and ``a_dec`` braking:
    ``t = sqrt(2 d / a_acc)`` if full acceleration arrives slower than ``v_end``; else the peak
    speed ``V`` solves ``V^2 / (2 a_acc) + (V^2 - v_end^2) / (2 a_dec) = d`` and
    ``t = V / a_acc + (V - v_end) / a_dec``.
    """
    if d <= 0:
        return 0.0
    if math.sqrt(2 * a_acc * d) <= v_end:
        return math.sqrt(2 * d / a_acc)
    V = math.sqrt((d + v_end ** 2 / (2 * a_dec)) / (0.5 / a_acc + 0.5 / a_dec))
    return V / a_acc + (V - v_end) / a_dec


def rotation_time_s(theta: float, alpha: float, c: float) -> float:
    """Least time [s] to turn ``theta`` [rad] from rest with ``|omega'| <= alpha + c |omega|^2``.

    The fastest growth of the rotated angle solves ``w' = alpha + c w^2``, ``theta' = w``:
    ``theta(t) = -ln(cos(sqrt(alpha c) t)) / c``, so ``t = arccos(exp(-c theta)) /
    sqrt(alpha c)`` (``sqrt(2 theta / alpha)`` for ``c = 0``).
    """
    if theta <= 0:
        return 0.0
    if c <= 0:
        return math.sqrt(2 * theta / alpha)
    return math.acos(math.exp(-c * theta)) / math.sqrt(alpha * c)


def position_time_s(p0_m, g: float, a_max: float, r_m: float) -> float:
    """Least time [s] for the position to enter the ball ``|p| <= r_m`` from ``p0_m`` at rest.

    With ``|m a + m g e_z| <= m a_max`` the displacement ``p(t) - p0 = int_0^t (t - s) a ds``
    lies in ``t^2 / 2`` times that ball of accelerations (convex), so entry needs
    ``|p0 - g t^2 / 2 e_z| <= a_max t^2 / 2 + r_m``; solved for the least ``t`` by bisection.
    """
    p0 = np.asarray(p0_m, dtype=float)

    def gap(t):
        s = 0.5 * t * t
        return float(np.linalg.norm(p0 - np.r_[0.0, 0.0, g * s])) - a_max * s - r_m

    if gap(0.0) <= 0:
        return 0.0
    lo, hi = 0.0, 1e-3
    while gap(hi) > 0:
        lo, hi = hi, 2 * hi
        if hi > 1e3:
            return math.inf
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if gap(mid) <= 0 else (mid, hi)
    return hi


def _box_maxima(model: Model, lo: np.ndarray, hi: np.ndarray, n_grid: int = 9):
    """Largest mean ``|tau_i|`` (3,) and ``|f_b|`` over the steering box at ``f = hi[3]``.

    A grid of ``n_grid^3`` points, then a bounded local search (L-BFGS-B) from the best one of
    each objective, so that a maximum between grid points is found too.
    """


    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(3)]
    G = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T
    P = np.column_stack([G, np.full(len(G), hi[3])])
    W = mean_wrench_batch(model, P)
    objectives = [lambda w, i=i: abs(w[3 + i]) for i in range(3)]
    objectives.append(lambda w: float(np.linalg.norm(w[0:3])))
    best = []
    for fun in objectives:
        vals = np.array([fun(w) for w in W])
        start = G[int(np.argmax(vals))]

        def neg(u3, fun=fun):
            return -fun(mean_wrench_batch(model, np.r_[u3, hi[3]][None])[0])

        res = minimize(neg, start, method="L-BFGS-B", bounds=list(zip(lo[:3], hi[:3],
                                                                        strict=True)),
                       options={"maxiter": 30, "eps": 1e-5})
        best.append(max(float(vals.max()), -float(res.fun)))
    return np.array(best[:3]), best[3]


def _gyro_coefficient(inertia) -> float:
    """``c`` with ``|I^-1 (w x I w)| <= c |w|^2`` for a diagonal inertia.

    Component ``i`` is ``(I_j - I_k) w_j w_k / I_i`` and ``|w_j w_k| <= |w|^2 / 2``.
    """
    I1, I2, I3 = (float(v) for v in inertia)
    return 0.5 * math.sqrt(((I2 - I3) / I1) ** 2 + ((I3 - I1) / I2) ** 2
                           + ((I1 - I2) / I3) ** 2)


def authority_bound(model: Model, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    n_grid: int = 9) -> AuthorityBound:
    """Lower bound on the time to the recovery tolerance from ``x0`` (at rest), any controller.

    The largest of three parts (``docs/mintime.md``): the rotation to the edge of the attitude
    tolerance (:func:`rotation_time_s`), the position's entry into the 2 mm ball
    (:func:`position_time_s`) and the climb or descent to it (:func:`travel_time_s`).  Assumes
    the wingbeat-mean wrench at rest (the within-wingbeat rocking and the damping by body
    motion left out) and a start at rest.
    """
    x0 = np.asarray(x0, dtype=float)
    tau, F = _box_maxima(model, lo, hi, n_grid)
    inertia = np.asarray(model.preset.body.inertia, dtype=float)
    alpha = float(np.linalg.norm(tau / inertia))
    c = _gyro_coefficient(inertia)
    q = x0[QUAT] / np.linalg.norm(x0[QUAT])
    theta0 = 2.0 * math.atan2(float(np.linalg.norm(q[1:])), abs(float(q[0])))
    # the Euler box max |angle| <= 3 deg lies in the geodesic ball of 3 x 3 deg
    theta = max(0.0, theta0 - 3 * math.radians(RECOVERY_ATTITUDE_DEG))
    r = RECOVERY_POSITION_MM * 1e-3
    g, a_max = model.g, F / model.mass
    dz = abs(float(x0[POS0 + 2])) - r
    up = x0[POS0 + 2] < 0
    a_acc = (a_max - g) if up else (g + a_max)
    a_dec = (g + a_max) if up else (a_max - g)
    v_end = math.sqrt(2 * a_dec * 2 * r)  # it must stop within the 2 r wide band
    parts = {"rotation": rotation_time_s(theta, alpha, c),
             "position": position_time_s(x0[POS], g, a_max, r),
             "altitude": travel_time_s(dz, a_acc, a_dec, v_end) if a_acc > 0 else math.inf}
    return AuthorityBound(torque_max_Nm=tau, force_max_N=F, alpha_max_radps2=alpha,
                          gyro_coefficient=c, rotation_rad=theta, parts_s=parts,
                          time_s=max(parts.values()), f_lo_hz=float(lo[3]))


# --- the study: ``mfi mintime`` -------------------------------------------------------------


def _problem(model: Model, kinematics: str, rho: float, x0: np.ndarray):
    """The problem on a family, with the family's LQR as reference and holder."""


    ctl, m, _ = build_controller("lqr", replace(model, kinematics=kinematics), rho=rho,
                                 kinematics=kinematics)
    return MinTimeProblem(m, x0, ctl.lo, ctl.hi, ctl.trim_state, ctl.trim_params), ctl


def controller_rows(model: Model, wingbeats: int = 200) -> list[dict]:
    """The paper's scenario under every controller that returns to the target (as ``mfi
    results`` flies it)."""

    runs = [(name, kin) for name, kin, _ in STUDY_RUNS]
    rows = []
    for name, kin in runs:
        ctl, m, f0 = build_controller(name, model, kinematics=kin)
        met = run_hover(ctl, m, wingbeats, f0_hz=f0).metrics
        rows.append({"controller": name, "kinematics": m.kinematics,
                     "recovered_at_wingbeat": met.recovered_at_wingbeat,
                     "recovered_at_s": met.recovered_at_s})
    return rows


def run_mintime(model: Model, families=("stroke",), rho: float | None = None,
                wingbeats: int = 200, progress=None, max_nfev: int = 200) -> dict:
    """Bound and optimum of the paper's scenario per family, and each controller against them.

    ``families``: the families to optimise (the authority bound is computed for every family a
    controller flies).  Returns a JSON-able dict (see :func:`write_mintime`).
    """

    rho = RHO_FREQUENCY if rho is None else rho
    x0 = hover_state(np.asarray(PAPER_POSITION_MM) * 1e-3, np.radians(PAPER_ATTITUDE_DEG))
    out = {"start": {"position_mm": list(PAPER_POSITION_MM),
                     "attitude_deg": list(PAPER_ATTITUDE_DEG)}, "rho": rho, "families": {}}

    def add(fam: str, optimise: bool) -> None:
        prob, _ = _problem(model, fam, rho, x0)
        bound = authority_bound(prob.model, x0, prob.lo, prob.hi)
        entry = {"bound": bound.to_json(), "optimum": None}
        if optimise:
            entry["optimum"] = _optimise(model, fam, rho, x0, bound, wingbeats, progress,
                                         max_nfev)
        out["families"][fam] = entry

    for fam in families:
        add(fam, True)
    ctl_rows = controller_rows(model, wingbeats)
    for fam in dict.fromkeys(r["kinematics"] for r in ctl_rows):
        if fam not in out["families"]:
            add(fam, False)
    for r in ctl_rows:
        fam = out["families"][r["kinematics"]]
        opt = fam["optimum"]
        k, t = r["recovered_at_wingbeat"], r["recovered_at_s"]
        r["over_bound_s"] = None if k is None else t / fam["bound"]["time_s"]
        best = opt["solution"] if opt else None
        r["over_optimum"] = None if (k is None or best is None) else k / best["n"]
        r["over_optimum_s"] = None if (k is None or best is None) else t / best["time_s"]
    out["controllers"] = ctl_rows
    return out


#: The search runs on this cheaper discretisation of the same model (a quarter of the RK4 steps,
#: half the span stations); its best horizon is then solved again, and moved by one wingbeat
#: at a time, on the model itself, so every reported solution is the full model's.
COARSE = Numerics(steps_per_wingbeat=16, span_stations=4)


def _optimise(model, kinematics, rho, x0, bound, wingbeats, progress, max_nfev) -> dict:

    coarse, c_lqr = _problem(replace(model, numerics=COARSE), kinematics, rho, x0)
    ref = simulate(coarse.model, x0, controller=c_lqr, n_wingbeats=wingbeats)
    k_ref = int(recovery_table(ref.states[None], np.array([ref.status.ok]))["recovered_at"][0])
    if k_ref < 0:
        return {"solution": None, "log": [], "note": "the LQR does not recover: no warm start"}
    n_lo = bound.wingbeats - 1
    first, log_c = min_time(coarse, (ref.states, ref.params, k_ref), n_lo, k_ref, step=3,
                            progress=progress, max_nfev=max_nfev)
    if first is None:
        return {"solution": None, "log_coarse": log_c, "log": []}
    prob, lqr = _problem(model, kinematics, rho, x0)
    # on the full model: the coarse optimum, raised one wingbeat at a time until it flies
    best, log = min_time(prob, (first.states, first.schedule, first.n), first.n - 1, first.n,
                         step=1, progress=progress, max_nfev=max_nfev)
    if best is None:
        return {"solution": None, "log_coarse": log_c, "log": log}
    check = replay(prob, best.schedule, lqr)
    t_s = float(np.sum(1.0 / best.schedule[:best.n, 3]))
    return {"solution": {"n": best.n, "time_s": t_s, "violation": best.violation, **check,
                         "schedule": best.schedule.tolist()},
            "coarse_n": first.n, "log_coarse": log_c, "log": log}


def table_lines(res: dict) -> list[str]:
    """The results as Markdown tables (bound per family, controllers against them)."""
    lines = ["| family | rotation [ms] | position [ms] | altitude [ms] | bound [ms] | bound "
             "[wingbeats] | optimised recovery [wingbeats, ms] | replayed open loop: "
             "recovered at |", "|---|---|---|---|---|---|---|---|"]
    for fam, e in res["families"].items():
        b, o = e["bound"], (e["optimum"] or {}).get("solution")
        p = b["parts_s"]
        opt = "–" if o is None else f"{o['n']}, {o['time_s'] * 1e3:.0f}"
        rep = "–" if o is None else f"{o['open_loop_recovered_at']}"
        lines.append(f"| `{fam}` | {p['rotation'] * 1e3:.1f} | {p['position'] * 1e3:.1f} | "
                     f"{p['altitude'] * 1e3:.1f} | {b['time_s'] * 1e3:.1f} | {b['wingbeats']} | "
                     f"{opt} | {rep} |")
    lines += ["", "| controller | family | recovered at [wingbeats, ms] | over the bound (time) | "
              "over the optimum (wingbeats, time) |", "|---|---|---|---|---|"]
    for r in res["controllers"]:
        k = r["recovered_at_wingbeat"]
        rec = "not recovered" if k is None else f"{k}, {r['recovered_at_s'] * 1e3:.0f}"
        ob = "–" if r["over_bound_s"] is None else f"{r['over_bound_s']:.2f}"
        oo = "–" if r["over_optimum"] is None else (f"{r['over_optimum']:.2f}, "
                                                    f"{r['over_optimum_s']:.2f}")
        lines.append(f"| `{r['controller']}` | `{r['kinematics']}` | {rec} | {ob} | {oo} |")
    return lines


def write_mintime(res: dict, out_dir) -> dict:
    """``mintime.json``, ``table.md`` and ``schedule-FAMILY.csv`` (the optimised parameters)."""

    d = claim_output(out_dir, "mintime")
    files = {"json": str(write_json_atomic(d / "mintime.json", res)),
             "table": str(write_text_atomic(d / "table.md", "\n".join(table_lines(res)) + "\n"))}
    for fam, e in res["families"].items():
        o = (e["optimum"] or {}).get("solution")
        if o is not None:
            rows = [[k, *u] for k, u in enumerate(o["schedule"])]
            files[f"schedule_{fam}"] = str(write_csv_atomic(
                d / f"schedule-{fam}.csv", ("wingbeat", *family(fam).params), rows))
    return files
