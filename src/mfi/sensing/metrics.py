"""What sensing costs a flight: the estimation error, and the recovery criterion of a suite
without absolute position.

Estimation error, per state group, over the wingbeat boundaries where the controller was given
an estimate (rows ``0 .. K - 1``): position ``|p_hat - p|`` [mm], velocity ``|v_hat - v|``
[m/s], attitude the angle of the error rotation ``q^-1 (x) q_hat`` [deg] and rate
``|omega_hat - omega|`` [rad/s]; the RMS over the rows and the worst row.

Recovery without absolute position (the ``onboard`` suite: nothing measures the horizontal
position, so no estimator can bring it back, only stop it from drifting).  A flight has
*recovered attitude and velocity at wingbeat k* when from wingbeat ``k`` to the end every
wingbeat has its mean velocity ``|p_{j+1} - p_j| / (t_{j+1} - t_j) <= RECOVERY_SPEED_MMPS``
(10 mm/s) and the attitude at both of its boundaries within ``RECOVERY_ATTITUDE_DEG`` (3 deg,
ZYX roll, pitch and yaw as in :mod:`mfi.experiments.hover`: the compass makes yaw observable),
for at least ``HOLD_WINGBEATS`` (20) wingbeats before the flight ends.  The wingbeat-mean
velocity is used because the velocity at a boundary is not zero on the hover orbit (the body
rocks within the wingbeat).  The position drift is reported beside it: the final horizontal
distance from the target, the final altitude error and the net horizontal displacement over the
last ``HOLD_WINGBEATS`` wingbeats divided by their duration.  10 mm/s is assumed: under one
body length (about 1 cm for the MFI) per second.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mfi.controllers import DEFAULT_CONTROLLER, DEFAULT_CONTROLLER_NO_POSITION
from mfi.recovery import HOLD_WINGBEATS, RECOVERY_ATTITUDE_DEG, held_from
from mfi.rotations import euler_from_quat
from mfi.slots import OMEGA, POS, POS0, QUAT, VEL

__all__ = ["RECOVERY_SPEED_MMPS", "estimation_error", "absolute_position",
           "recovery_criterion", "default_controller", "velocity_recovery_table", "CRITERIA"]

RECOVERY_SPEED_MMPS = 10.0
_XY = slice(POS0, POS0 + 2)  # the horizontal position in the state

#: The recovery criteria by name: position and attitude (``mfi.experiments.hover``), or
#: attitude and velocity with the drift reported (this module).
CRITERIA = ("position-attitude", "attitude-velocity")


def absolute_position(sensors) -> bool:
    """Whether a sensor list measures the absolute position: a sensor declares ``"position"``
    in its ``measures`` (motion capture, a state sensor); ``None`` (no measurement path, the
    true state) does."""
    if sensors is None:
        return True
    return any("position" in s.measures for s in sensors)


def recovery_criterion(sensors) -> str:
    """The name in :data:`CRITERIA` that applies to flights on these sensors (None: the true
    state): position and attitude with absolute position, else attitude and velocity."""
    return CRITERIA[0] if absolute_position(sensors) else CRITERIA[1]


def default_controller(sensors) -> str:
    """The controller flown when none is named: :data:`mfi.controllers.DEFAULT_CONTROLLER`,
    or :data:`mfi.controllers.DEFAULT_CONTROLLER_NO_POSITION` for sensors (a suite's, or
    None: the true state) that measure no absolute horizontal position (:func:`absolute_position`).
    """
    return DEFAULT_CONTROLLER if absolute_position(sensors) else DEFAULT_CONTROLLER_NO_POSITION


def estimation_error(states: np.ndarray, estimates: np.ndarray) -> dict:
    """RMS and worst estimation error per state group (module docstring).

    Parameters
    ----------
    states : (K + 1, 13) or (K, 13) true states at the wingbeat boundaries.
    estimates : (K, 13) the estimates at the same boundaries.

    Returns
    -------
    dict: ``{"position_mm" | "velocity_mps" | "attitude_deg" | "rate_radps":
    {"rms": float, "worst": float}}``; None entries for ``K = 0`` (JSON has no NaN).
    """
    X = np.asarray(states, dtype=float)[:len(estimates)]
    E = np.asarray(estimates, dtype=float)
    qa = X[:, QUAT] / np.linalg.norm(X[:, QUAT], axis=1, keepdims=True)
    qb = E[:, QUAT] / np.linalg.norm(E[:, QUAT], axis=1, keepdims=True)
    c = np.clip(np.abs(np.sum(qa * qb, axis=1)), 0.0, 1.0)
    err = {"position_mm": 1e3 * np.linalg.norm(E[:, POS] - X[:, POS], axis=1),
           "velocity_mps": np.linalg.norm(E[:, VEL] - X[:, VEL], axis=1),
           "attitude_deg": np.degrees(2.0 * np.arccos(c)),
           "rate_radps": np.linalg.norm(E[:, OMEGA] - X[:, OMEGA], axis=1)}
    if len(E) == 0:
        return {k: {"rms": None, "worst": None} for k in err}
    return {k: {"rms": float(np.sqrt(np.mean(v ** 2))), "worst": float(v.max())}
            for k, v in err.items()}


def velocity_recovery_table(states: np.ndarray, t_s: np.ndarray,
                            completed: np.ndarray | None = None) -> dict:
    """The attitude-and-velocity recovery of flights (module docstring), vectorised.

    Parameters
    ----------
    states : (B, K + 1, 13).  t_s : (B, K + 1) [s].
    completed : (B,) bool, optional; False for flights that stopped early (never recovered).

    Returns
    -------
    dict of arrays (B,): ``recovered_at`` (-1 if never), ``final_speed_mmps`` (last
    wingbeat's mean speed), ``drift_mmps`` (net horizontal displacement over the last
    ``HOLD_WINGBEATS`` wingbeats over their duration), ``final_horizontal_mm``,
    ``final_altitude_mm``.
    """
    X, T = np.asarray(states, dtype=float), np.asarray(t_s, dtype=float)
    dt = np.diff(T, axis=1)  # (B, K); zero on padded rows
    dp = np.diff(X[..., POS], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(dt[..., None] > 0, dp / dt[..., None], np.nan)
    speed = 1e3 * np.linalg.norm(v, axis=-1)
    att = np.degrees(np.abs(euler_from_quat(X[..., QUAT])).max(axis=-1))
    ok = (speed <= RECOVERY_SPEED_MMPS) & (att[:, :-1] <= RECOVERY_ATTITUDE_DEG) & (
        att[:, 1:] <= RECOVERY_ATTITUDE_DEG)
    K = ok.shape[1]
    k = held_from(ok, completed, per_boundary=False)
    tail = slice(max(0, K - HOLD_WINGBEATS), None)
    span = T[:, -1] - T[:, tail.start]
    with np.errstate(divide="ignore", invalid="ignore"):
        drift = np.where(span > 0, 1e3 * np.linalg.norm(
            X[:, -1, _XY] - X[:, tail.start, _XY], axis=-1) / span, np.nan)
    return {"recovered_at": k,
            "final_speed_mmps": speed[:, -1] if K else np.full(len(X), np.nan),
            "drift_mmps": drift,
            "final_horizontal_mm": 1e3 * np.linalg.norm(X[:, -1, _XY], axis=-1),
            "final_altitude_mm": 1e3 * X[:, -1, POS0 + 2]}


def _finite(v) -> float | None:
    """``v`` as a float, or None where it is not finite (JSON has no NaN)."""
    v = float(v)
    return v if np.isfinite(v) else None


def hover_sensing_report(rec, sensing, metrics):
    """The recovery metrics and the sensing report of a hover flight under ``sensing``
    (:class:`mfi.sensing.suites.Sensing`).

    Returns ``(metrics, report)``: ``metrics`` as given for a suite with absolute position, or
    with ``recovered_at_wingbeat`` / ``recovered_at_s`` of the attitude-and-velocity criterion
    for one without; ``report`` the suite, estimator, criterion, estimation error and, without
    absolute position, the drift figures (:func:`velocity_recovery_table`).
    """
    report = {**sensing.to_json(), "recovery_criterion": recovery_criterion(sensing.sensors)}
    if rec.estimates is not None:
        report["estimation_error"] = estimation_error(rec.states, rec.estimates)
    if absolute_position(sensing.sensors):
        return metrics, report
    t = velocity_recovery_table(rec.states[None], rec.t_s[None], np.array([rec.status.ok]))
    k = int(t["recovered_at"][0])
    report |= {"recovery_speed_mmps": RECOVERY_SPEED_MMPS,
               "drift": {n: _finite(t[n][0]) for n in ("final_speed_mmps", "drift_mmps",
                                                       "final_horizontal_mm",
                                                       "final_altitude_mm")}}
    return replace(metrics, recovered_at_wingbeat=None if k < 0 else k,
                   recovered_at_s=None if k < 0 else float(rec.t_s[k])), report
