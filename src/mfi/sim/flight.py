"""The flight loop's public face: :func:`simulate` (one flight) and :func:`simulate_batch`.

Both run the compiled loop of :mod:`mfi.sim.kernel` when the controller has a compiled law (every
built-in controller, and open-loop schedules); a batch takes the lane-vectorised kernel of
:mod:`mfi.sim.lanes` where it applies (``lanes=False``: the scalar one).  A controller without a
compiled law, a measurement path (sensors and an estimator) or a position-dependent wind run the
same wingbeat kernel from a Python loop instead, one wingbeat at a time, with the same padding
and status conventions; a measurement path whose sensors and estimator have compiled forms flies
the compiled sensed loop registered in :mod:`mfi.sim.sensed`.

The compiled loop flies in parts (:data:`PART_WINGBEATS`, :data:`PART_FLIGHT_WINGBEATS`) and
returns to Python between them, where a pending Ctrl-C is raised as ``KeyboardInterrupt``; the
Python loop returns at every wingbeat.  The parts do not change the flight (bit for bit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numba
import numpy as np

from mfi.aero.hinge import HINGE_SIZE, SETTLE_MAX_WINGBEATS, settle_hinge
from mfi.body import STATE_SIZE, interpolate_state
from mfi.control.protocol import check_kinematics, compiled_law
from mfi.control.schedule import Schedule
from mfi.disturbances.impacts import IMPULSE_COLUMNS, Impulse, pack_impulses
from mfi.disturbances.wind import STILL_AIR, Wind, WindTable, sample_wind
from mfi.errors import MfiInputError
from mfi.model import I_MASS, N_PACKED, Model
from mfi.sim.kernel import (
    batch_part,
    batch_start,
    fly_part,
    fly_start,
    is_extended,
    wingbeat_kernel,
    wingbeat_kernel_extended,
)
from mfi.sim.lanes import lane_work, lanes_eligible, lanes_part
from mfi.sim.record import BatchRecord, FlightRecord, Samples
from mfi.sim.sensed import fly as fly_sensed
from mfi.sim.status import FlightStatus, envelope_code, params_valid
from mfi.slots import I_HINGE, N_STATE, POS

__all__ = ["wingbeat", "settled_hinge", "simulate", "simulate_batch", "PART_WINGBEATS",
           "PART_FLIGHT_WINGBEATS"]

#: Wingbeats of one flight flown by the compiled loop between two returns to Python (where a
#: pending Ctrl-C is raised): about 0.3 s at the single-flight speed of ``mfi bench`` (3200
#: wingbeats/s), and few enough calls that their overhead (microseconds) does not show.
PART_WINGBEATS = 1024
#: The same for a batch, in flight-wingbeats per thread: a part of a batch of ``B`` flights on
#: ``t`` threads is ``max(1, PART_FLIGHT_WINGBEATS * t // B)`` wingbeats; a batch of more than
#: ``PART_FLIGHT_WINGBEATS * t`` flights is flown in groups of that many flights, one after the
#: other, so that a part stays one wingbeat of at most that many flights.
PART_FLIGHT_WINGBEATS = 1024


def _params(params) -> np.ndarray:
    u = np.asarray(params, dtype=float)
    if u.shape != (4,) or not params_valid(u):
        raise MfiInputError(f"wing parameters must be 4 finite numbers (alpha_r, alpha_l, gamma, "
                            f"f > 0), got {params!r}")
    return u


def wingbeat(model: Model, x: np.ndarray, params, hinge=None) -> tuple[np.ndarray, np.ndarray]:
    """One wingbeat in still air from time 0: returns ``(x_next (13,), mean_wrench_b (6,))``.

    With a passive hinge the wings start in ``hinge`` (4,), by default in the settled pitch
    motion of these parameters with the body held at ``x`` (:func:`settled_hinge`): the pitch
    motion is fast beside the body's, so that the wingbeat map of the body alone (trim,
    linearisation) is the map on that slow manifold.
    """
    u = _params(params)
    x = np.asarray(x, dtype=float)
    x_out, w = np.empty(STATE_SIZE), np.empty(6)
    h0, h1 = np.empty(0), np.empty(0)
    if model.packed[I_HINGE] != 0.0:
        h0 = settled_hinge(model, x, u)[0] if hinge is None else np.array(hinge, dtype=float)
        h1 = np.empty(HINGE_SIZE)
    _kernel(model.packed)(x, u, model.packed, model.span, model.numerics.steps_per_wingbeat,
                          0.0, 0.0, 1.0, STILL_AIR.v_w, np.zeros((0, IMPULSE_COLUMNS)), 0, x_out,
                          w, np.empty((0, N_STATE)), np.empty((0, 6)), np.empty((2, 3, 6)),
                          np.empty((4, N_STATE)), np.empty(N_STATE), h0, h1,
                          *_hinge_work())
    return x_out, w


def _hinge_work() -> tuple[np.ndarray, np.ndarray]:
    """The hinge work arrays of :func:`mfi.sim.kernel.wingbeat_kernel_extended`."""
    return np.empty((4, HINGE_SIZE)), np.empty(HINGE_SIZE)


def _kernel(P: np.ndarray):
    """The wingbeat kernel of packed physics ``P`` with the signature of
    :func:`mfi.sim.kernel.wingbeat_kernel_extended` (the plain kernel ignores the hinge
    arrays)."""
    if is_extended(P):
        return wingbeat_kernel_extended
    return _plain


def _plain(*args):
    """:func:`mfi.sim.kernel.wingbeat_kernel` called with the extended kernel's arguments (the
    hinge states and work arrays left out)."""
    return wingbeat_kernel(*args[:-4])


def settled_hinge(model: Model, x: np.ndarray, params, record: bool = False):
    """The periodic pitch motion of wings on the model's hinge, the body held in state ``x``.

    Returns
    -------
    (array (4,), array (6,), array (n + 1, 4) or None)
        The hinge state at the wingbeat boundary of the settled orbit, the mean body wrench
        over its wingbeat [N, N m], and with ``record`` the hinge state at its RK4 steps.

    Raises
    ------
    MfiInputError
        If the model has no hinge, or the pitch motion does not settle.
    """
    if model.packed[I_HINGE] == 0.0:
        raise MfiInputError(f"preset {model.preset.name!r} has no [hinge]: its rotation is "
                            "prescribed by the kinematics")
    u = _params(params)
    n = model.numerics.steps_per_wingbeat
    hs, w = np.full(HINGE_SIZE, np.nan), np.empty(6)
    rec = np.empty((n + 1 if record else 0, HINGE_SIZE))
    beats = settle_hinge(np.asarray(x, dtype=float), u, model.packed, model.span, n, hs, w, rec)
    if beats > SETTLE_MAX_WINGBEATS:
        raise MfiInputError(f"the pitch motion on the hinge of preset {model.preset.name!r} did "
                            f"not settle in {SETTLE_MAX_WINGBEATS} wingbeats at parameters "
                            f"{u.tolist()}; check [hinge] stiffness, damping and inertia")
    return hs, w, (rec if record else None)


def _hinge_buffer(P: np.ndarray, *shape: int) -> np.ndarray:
    """The hinge states of flights of packed physics ``P``: NaN (settle at the start) with a
    hinge, an empty last axis without one."""
    hinged = bool(np.any(np.asarray(P)[..., I_HINGE] != 0.0))
    return np.full((*shape, HINGE_SIZE), np.nan) if hinged else np.empty((*shape, 0))


def _detail(code: int, u_bad: np.ndarray) -> tuple[FlightStatus, str]:
    st = FlightStatus(int(code))
    if st is FlightStatus.INVALID_PARAMS:
        return st, f"{st.text} {np.asarray(u_bad).tolist()}"
    return st, st.text


def _controller(schedule, controller, n_wingbeats) -> tuple[object, int]:
    if (schedule is None) == (controller is None):
        raise MfiInputError("give exactly one of schedule (open loop) or controller")
    if schedule is not None:
        controller = schedule if isinstance(schedule, Schedule) else Schedule(schedule)
        n_wingbeats = len(controller.params) if n_wingbeats is None else n_wingbeats
    if n_wingbeats is None or int(n_wingbeats) != n_wingbeats or n_wingbeats < 0:
        raise MfiInputError(f"n_wingbeats must be a non-negative integer, got {n_wingbeats!r}")
    return controller, int(n_wingbeats)


def _wind_table(wind: Wind | None, controller, model: Model, n_wingbeats: int) -> WindTable:
    """A time-only wind sampled for a whole flight: spacing half the shortest RK4 step."""
    if wind is None:
        return STILL_AIR
    lo, hi = (float(np.asarray(getattr(controller, a, np.full(4, np.nan)))[3])
              for a in ("lo", "hi"))
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise MfiInputError("a wind needs the controller's frequency limits lo[3] <= hi[3] "
                            "(positive, finite) to know how long the flight lasts")
    n = model.numerics.steps_per_wingbeat
    return sample_wind(wind, (n_wingbeats + 1) / lo, 0.5 / (n * hi))


def _position_dependent(wind) -> bool:
    return bool(getattr(wind, "position_dependent", False))


def simulate(model: Model, x0: np.ndarray, schedule: np.ndarray | None = None, *,
             controller=None, n_wingbeats: int | None = None, record_within: bool = False,
             packed: np.ndarray | None = None, wind: Wind | None = None,
             impulses: Sequence[Impulse] | None = None, sensors=None, estimator=None,
             seed: int = 0, use_compiled: bool = True,
             part_wingbeats: int = PART_WINGBEATS) -> FlightRecord:
    """Fly one flight, open loop from a schedule or closed loop with a controller.

    Parameters
    ----------
    model : Model
    x0 : array, shape (13,)
        Initial state.
    schedule : array, shape (N, 4), optional
        Parameters ``(alpha_r, alpha_l, gamma, f)`` per wingbeat (open loop).
    controller : Controller, optional
        See :mod:`mfi.control.protocol`; its kinematics must be the model's.
    n_wingbeats : int, optional
        Wingbeats to fly (defaults to ``len(schedule)``).
    record_within : bool
        Also record the state and wrench at every RK4 step.
    packed : array, shape (N_PACKED,), optional
        Physics parameters instead of ``model.packed`` (see :meth:`Model.perturbed_packed`).
    wind : Wind, optional
        Moving air (:mod:`mfi.disturbances.wind`), added to ``model.wind_w``.
    impulses : sequence of Impulse, optional
        Momentum kicks (:mod:`mfi.disturbances.impacts`).
    sensors : sequence of Sensor, optional; estimator : Estimator, optional
        The measurement path (:mod:`mfi.sensing.protocol`): the controller is given the
        estimator's output instead of the true state.  Give both or neither.
    seed : int or tuple of int
        Seed of the sensors' noise streams: sensor ``i`` draws from
        ``numpy.random.default_rng([*seed, i])``.
    use_compiled : bool
        Run a compiled controller law in the compiled loop (False: call ``update`` from Python,
        for debugging; the result is the same).
    part_wingbeats : int
        Wingbeats the compiled loop flies between two returns to Python, where an interrupt
        is heard; the result does not depend on it.

    Returns
    -------
    FlightRecord
    """
    _check_part(part_wingbeats)
    controller, N = _controller(schedule, controller, n_wingbeats)
    check_kinematics(model, controller)
    sensors = _check_sensing(sensors, estimator)
    P = _packed(model, packed)
    imp = pack_impulses(impulses)
    x0 = _state(x0)
    law = compiled_law(controller)
    if law is not None and use_compiled and not sensors and not _position_dependent(wind):
        table = _wind_table(wind, controller, model, N)
        n = model.numerics.steps_per_wingbeat
        X, U, W, T, Xf, Wf = _buffers(N, n, record_within)
        H = _hinge_buffer(P, N + 1)
        c, done, i_imp = law.c0.copy(), 0, 0
        code = int(fly_start(x0, X, T))
        # in parts, so that an interrupt (Ctrl-C) is raised between them: compiled code
        # cannot see it
        while code == 0 and done < N:
            done, code, i_imp = fly_part(P, model.span, n, law.kind, law.data, c, table.t0_s,
                                         table.dt_s, table.v_w, imp, i_imp, done,
                                         min(N, done + part_wingbeats), X, U, W, T, Xf, Wf, H)
        return _record(model, X, U, W, T, Xf, Wf, done, code, record_within, H)
    if (sensors and law is not None and use_compiled and not _position_dependent(wind)
            and not is_extended(P)):  # the compiled sensed flight, where it has one
        rec = fly_sensed(model, P, x0, controller, N, _wind_table(wind, controller, model, N),
                         imp, sensors, estimator, seed, record_within)
        if rec is not None:
            return rec
    return _fly_python(model, P, x0, controller, N, wind, imp, record_within, sensors,
                       estimator, seed)


def _check_part(part_wingbeats) -> None:
    if (isinstance(part_wingbeats, bool) or not isinstance(part_wingbeats, int | np.integer)
            or part_wingbeats < 1):
        raise MfiInputError(f"part_wingbeats must be an integer >= 1, got {part_wingbeats!r}")


def _buffers(N: int, n: int, record_within: bool) -> tuple[np.ndarray, ...]:
    """Outputs of one flight: X, U, W, T and the within-wingbeat records Xf, Wf."""
    fine = (N, n + 1) if record_within else (N, 0)
    return (np.empty((N + 1, STATE_SIZE)), np.empty((N, 4)), np.empty((N, 6)), np.empty(N + 1),
            np.empty((*fine, STATE_SIZE)), np.empty((*fine, 6)))


def _state(x0) -> np.ndarray:
    x = np.array(x0, dtype=float)
    if x.shape != (STATE_SIZE,):
        raise MfiInputError(f"the initial state must have shape (13,), got {x.shape}")
    return x


def _packed(model: Model, packed) -> np.ndarray:
    P = model.packed if packed is None else np.ascontiguousarray(packed, dtype=float)
    if P.shape[-1] != N_PACKED:
        raise MfiInputError(f"packed parameters must have {N_PACKED} slots, got {P.shape}")
    return P


def _check_sensing(sensors, estimator) -> list:
    if sensors is None and estimator is None:
        return []
    if sensors is None or estimator is None:
        raise MfiInputError("the measurement path needs both sensors and an estimator")
    sensors = [sensors] if hasattr(sensors, "measure") else list(sensors)
    names = [s.name for s in sensors]
    if len(set(names)) != len(names):
        raise MfiInputError(f"sensor names must be unique, got {names}")
    return sensors


def _record(model, X, U, W, T, Xf, Wf, done, code, record_within, H) -> FlightRecord:
    status, detail = _detail(code, U[done] if done < len(U) else U[:0])
    fine = {}
    if record_within:
        n = model.numerics.steps_per_wingbeat
        tf = T[:done, None] + np.linspace(0.0, 1.0, n + 1)[None, :] / U[:done, 3:4]
        fine = {"t_fine_s": tf, "states_fine": Xf[:done].copy(), "wrench_fine": Wf[:done].copy()}
    return FlightRecord(t_s=T[:done + 1].copy(), states=X[:done + 1].copy(),
                        params=U[:done].copy(), mean_wrench_b=W[:done].copy(), status=status,
                        status_detail=detail, hinge=H[:done + 1].copy() if H.shape[-1] else None,
                        **fine)


def _fly_python(model, P, x0, controller, N, wind, imp, record_within, sensors, estimator,
                seed) -> FlightRecord:
    """The flight loop with the controller (and sensors, estimator) called from Python."""
    n = model.numerics.steps_per_wingbeat
    X, U, W, T, Xf, Wf = _buffers(N, n, record_within)
    H = _hinge_buffer(P, N + 1)
    kernel = _kernel(P)
    work = np.empty((2, 3, 6)), np.empty((4, N_STATE)), np.empty(N_STATE)
    hwork = _hinge_work()
    table = STILL_AIR if _position_dependent(wind) else _wind_table(wind, controller, model, N)
    sense = _Sensing(sensors, estimator, seed, N, n, float(P[I_MASS])) if sensors else None
    X[0], T[0] = x0, 0.0
    code, done, i_imp = int(envelope_code(X[0])), 0, 0
    c = controller.init()
    while code == 0 and done < N:
        j = done
        if sense is None:
            seen = X[j]
        else:
            fine = None if j == 0 else (T[j - 1], U[j - 1, 3], *(
                (Xf[j - 1], Wf[j - 1]) if record_within else (sense.xf, sense.wf)))
            seen = sense.estimate(j, T[j], X[j], U[j - 1] if j else None, fine)
        u, c = controller.update(seen.copy(), c)
        u = np.asarray(u, dtype=float)
        if u.shape != (4,):
            raise MfiInputError(f"controller {getattr(controller, 'name', controller)!r} "
                                f"returned parameters of shape {u.shape}; update must return 4")
        U[j] = u
        if not params_valid(U[j]):
            code = int(FlightStatus.INVALID_PARAMS)
            break
        if _position_dependent(wind):
            h2 = 0.5 / (n * U[j, 3])
            table = sample_wind(wind, 1.0 / U[j, 3], h2, T[j], X[j, POS])
        # with sensors the within-wingbeat record is always taken (into the sensing's own
        # buffers unless asked for): sensors sample inside the wingbeat and read the
        # specific force at the boundary; recording does not change the integration
        rx, rw = (Xf[j], Wf[j]) if (record_within or sense is None) else (sense.xf, sense.wf)
        hinged = H.shape[1] > 0
        if hinged and j == 0:
            settle_hinge(X[0], U[0], P, model.span, n, H[0], np.empty(6),
                         np.empty((0, HINGE_SIZE)))
        hj = (H[j], H[j + 1]) if hinged else (H[0], H[0])
        i_imp = kernel(X[j], U[j], P, model.span, n, T[j], table.t0_s, table.dt_s, table.v_w,
                       imp, i_imp, X[j + 1], W[j], rx, rw, *work, *hj, *hwork)
        T[j + 1] = T[j] + 1.0 / U[j, 3]
        code = int(envelope_code(X[j + 1]))
        if code == 0 and hinged and not np.all(np.isfinite(H[j + 1])):
            code = int(FlightStatus.NONFINITE)
        if code == 0:
            done = j + 1
    rec = _record(model, X, U, W, T, Xf, Wf, done, code, record_within, H)
    return rec if sense is None else replace(rec, **sense.result(done))


class _Sensing:
    """Sensor and estimator memories of one flight, and what they produced.

    At boundary ``j`` each sensor gives its samples in ``(T[j-1], T[j]]`` (at ``j = 0`` the
    one at ``t = 0``): a boundary-sampled sensor (``rate_hz = 0``) the sample of the boundary
    state; a clocked one those at ``m / rate_hz``, from the state and specific force of the
    wingbeat just flown, interpolated linearly between its RK4 step boundaries (quaternion
    renormalised).  The specific force is the recorded aerodynamic force (B) over the mass;
    gravity is not in it.  Before the first wingbeat the wings have not moved: ``a_b = 0``.
    """

    def __init__(self, sensors, estimator, seed: int, N: int, n: int, mass_kg: float):
        key = list(seed) if isinstance(seed, tuple | list) else [seed]
        if not key or not all(isinstance(k, int | np.integer) and not isinstance(k, bool)
                              and k >= 0 for k in key):
            raise MfiInputError(f"seed must be an integer >= 0 (or a tuple of them), got "
                                f"{seed!r}")
        self.sensors, self.estimator, self.n, self.mass = sensors, estimator, n, mass_kg
        self.rates = [_rate(s) for s in sensors]
        self.rngs = [np.random.default_rng([*map(int, key), i]) for i in range(len(sensors))]
        self.s = [s.init(r) for s, r in zip(sensors, self.rngs, strict=True)]
        self.next_m = [0] * len(sensors)  # clock index of each sensor's next sample
        self.e = estimator.init()
        self.t = {s.name: [] for s in sensors}
        self.y = {s.name: [] for s in sensors}
        self.Xhat = np.empty((N, STATE_SIZE))
        self.xf, self.wf = np.empty((n + 1, STATE_SIZE)), np.empty((n + 1, 6))

    def _inputs(self, t: float, fine) -> tuple[np.ndarray, np.ndarray]:
        """State (13,) and specific force (3,) at ``t`` inside the wingbeat ``fine``."""
        t0, f, xf, wf = fine
        tau = min(max((t - t0) * f * self.n, 0.0), float(self.n))
        i = min(int(tau), self.n - 1)
        w = tau - i
        x = interpolate_state(xf[i], xf[i + 1], w)
        a = (wf[i, 0:3] + w * (wf[i + 1, 0:3] - wf[i, 0:3])) / self.mass
        return x, a

    def estimate(self, j: int, t: float, x: np.ndarray, u_prev, fine) -> np.ndarray:
        a_end = np.zeros(3) if fine is None else fine[3][self.n, 0:3] / self.mass
        y = {}
        for i, sensor in enumerate(self.sensors):
            ts, ys = [], []
            if self.rates[i] == 0.0:
                ts.append(float(t))
                ys.append(self._measure(i, t, x.copy(), a_end))
            else:
                while self.next_m[i] / self.rates[i] <= t:
                    tm = self.next_m[i] / self.rates[i]
                    xm, am = (x.copy(), a_end) if fine is None else self._inputs(tm, fine)
                    ts.append(tm)
                    ys.append(self._measure(i, tm, xm, am))
                    self.next_m[i] += 1
            size = int(sensor.size)
            y[sensor.name] = Samples(np.array(ts, dtype=float),
                                     np.array(ys, dtype=float).reshape(len(ts), size))
            self.t[sensor.name].append(y[sensor.name].t_s)
            self.y[sensor.name].append(y[sensor.name].y)
        xh, self.e = self.estimator.update(float(t), y, u_prev, self.e)
        xh = np.asarray(xh, dtype=float)
        if xh.shape != (STATE_SIZE,):
            raise MfiInputError(f"estimator {getattr(self.estimator, 'name', '?')!r} returned "
                                f"an estimate of shape {xh.shape}; update must return 13")
        self.Xhat[j] = xh
        return self.Xhat[j]

    def _measure(self, i: int, t: float, x: np.ndarray, a_b: np.ndarray) -> np.ndarray:
        y, self.s[i] = self.sensors[i].measure(float(t), x, self.s[i], self.rngs[i], a_b.copy())
        return y

    def result(self, done: int) -> dict:
        """Samples consumed at boundaries ``0 .. done - 1`` and the ``done`` estimates."""
        meas = {}
        for s in self.sensors:
            ts, ys = self.t[s.name][:done], self.y[s.name][:done]
            meas[s.name] = Samples(np.concatenate(ts) if ts else np.empty(0),
                                   np.concatenate(ys) if ys else np.empty((0, int(s.size))))
        return {"measurements": meas, "estimates": self.Xhat[:done].copy()}


def _rate(sensor) -> float:
    r = getattr(sensor, "rate_hz", 0.0)
    try:
        r = float(r)
    except (TypeError, ValueError):
        r = math.nan
    if not (math.isfinite(r) and r >= 0):
        raise MfiInputError(f"sensor {getattr(sensor, 'name', sensor)!r}: rate_hz must be a "
                            f"finite number >= 0 (0: one sample per wingbeat), got {r!r}")
    return r


def simulate_batch(model: Model, X0: np.ndarray, schedule: np.ndarray | None = None, *,
                   controller=None, n_wingbeats: int | None = None,
                   packed: np.ndarray | None = None, wind=None, impulses=None,
                   parallel: bool = True, part_wingbeats: int | None = None,
                   lanes: bool = True) -> BatchRecord:
    """Fly ``B`` flights in parallel over the cores.

    Parameters
    ----------
    X0 : array, shape (B, 13)
        Initial states.
    schedule : array, shape (B, N, 4), optional
        Open loop: the parameters of each flight.
    controller : Controller, optional
        Closed loop: one controller (designed on the nominal model) for every flight.
    n_wingbeats : int, optional
        Wingbeats per flight under a controller.
    packed : array, shape (B, N_PACKED), optional
        Per-flight physics (see :meth:`Model.perturbed_packed`); ``model.packed`` for all.
    wind : Wind or sequence of B winds, optional
    impulses : sequence of B sequences of Impulse, optional
    parallel : bool
        Use all numba threads (False: one core).  Results do not depend on it.
    part_wingbeats : int, optional
        Wingbeats the compiled loop flies between two returns to Python, where an interrupt
        is heard (default: from :data:`PART_FLIGHT_WINGBEATS`); results do not depend on it.
    lanes : bool
        True (default): fly the lane-vectorised kernel (:mod:`mfi.sim.lanes`, about 8 times
        faster) wherever it applies (:func:`mfi.sim.lanes.lanes_eligible`); its flights equal
        the scalar batch kernel's to rounding (about 1e-14 relative), not bit for bit, and do
        not depend on the other flights of the call, the group or part sizes or the threads.
        False: the scalar batch kernel :func:`mfi.sim.kernel.batch_part`, whose flights equal
        :func:`simulate`'s bit for bit.

    Returns
    -------
    BatchRecord
    """
    if part_wingbeats is not None:
        _check_part(part_wingbeats)
    X0 = np.ascontiguousarray(X0, dtype=float)
    if X0.ndim != 2 or X0.shape[1] != STATE_SIZE or X0.shape[0] < 1:
        raise MfiInputError(f"simulate_batch needs X0 of shape (B, 13), B >= 1, got {X0.shape}")
    B = X0.shape[0]
    ctls, N = _batch_controllers(B, schedule, controller, n_wingbeats)
    check_kinematics(model, ctls[0])  # a schedule batch: all alike
    P = _packed(model, np.tile(model.packed, (B, 1)) if packed is None else packed)
    if P.shape != (B, N_PACKED):
        raise MfiInputError(f"packed must have shape ({B}, {N_PACKED}), got {P.shape}")
    winds = list(wind) if isinstance(wind, list | tuple) else [wind] * B
    imps = [None] * B if impulses is None else list(impulses)
    if len(winds) != B or len(imps) != B:
        raise MfiInputError(f"give one wind and one impulse list per flight ({B})")
    laws = [compiled_law(c) for c in ctls]
    if any(law is None for law in laws) or any(_position_dependent(w) for w in winds):
        recs = [simulate(model, X0[b], controller=ctls[b], n_wingbeats=N, packed=P[b],
                         wind=winds[b], impulses=imps[b]) for b in range(B)]
        return _stack(recs, N)
    cdata = np.ascontiguousarray(np.stack([law.data for law in laws]))
    c0 = np.ascontiguousarray(np.stack([law.c0 for law in laws]))  # carried, in place
    tables, index = _batch_wind(winds, ctls, model, N)
    imp = _batch_impulses(imps)
    X, U = np.zeros((B, N + 1, STATE_SIZE)), np.zeros((B, N, 4))
    W, T = np.zeros((B, N, 6)), np.zeros((B, N + 1))
    H = _hinge_buffer(P, B, N + 1)
    done, code = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
    threads = numba.get_num_threads()
    used = threads if parallel else 1
    group = max(1, PART_FLIGHT_WINGBEATS * used)  # flights flown together
    part = (max(1, PART_FLIGHT_WINGBEATS * used // min(B, group)) if part_wingbeats is None
            else part_wingbeats)
    cursor = np.zeros(B, dtype=np.int64)
    wt0, wdt, v_w = tables
    part_kernel = _batch_kernel(P, lanes, min(B, group), c0.shape[1],
                                model.numerics.steps_per_wingbeat)
    numba.set_num_threads(used)
    try:
        batch_start(X0, X, T, done, code)
        # flights are independent: each group of them, in parts, is what one call flies; the
        # slices along the flight axis are contiguous views, written in place
        for g in range(0, B, group):
            s = slice(g, min(B, g + group))
            j = 0
            # in parts, so that an interrupt is raised between them (see simulate)
            while j < N and np.any((code[s] == 0) & (done[s] == j)):
                j1 = min(N, j + part)
                part_kernel(P[s], model.span, model.numerics.steps_per_wingbeat, laws[0].kind,
                            cdata[s], c0[s], wt0, wdt, v_w, index[s], imp[s], cursor[s], j, j1,
                            X[s], U[s], W[s], T[s], done[s], code[s], H[s])
                j = j1
    finally:
        numba.set_num_threads(threads)
    st = [_detail(code[b], U[b, done[b]] if done[b] < N else U[b, :0]) for b in range(B)]
    for b in range(B):  # the padding convention of BatchRecord
        k = done[b]
        X[b, k + 1:], T[b, k + 1:], U[b, k:], W[b, k:] = X[b, k], T[b, k], 0.0, 0.0
        H[b, k + 1:] = H[b, k]
    return BatchRecord(t_s=T, states=X, params=U, mean_wrench_b=W, wingbeats=done,
                       status=[s[0] for s in st], status_detail=[s[1] for s in st],
                       hinge=H if H.shape[-1] else None)


def _batch_kernel(P: np.ndarray, lanes: bool, flights: int, memory: int, steps: int):
    """The part kernel of a batch: :func:`mfi.sim.lanes.lanes_part` with its work arrays for up
    to ``flights`` flights at a time (``steps`` RK4 steps per wingbeat), where ``lanes`` and
    :func:`~mfi.sim.lanes.lanes_eligible` allow, else :func:`mfi.sim.kernel.batch_part`."""
    if not (lanes and lanes_eligible(P)):
        return batch_part
    work = lane_work(flights, memory, steps)
    return lambda *args: lanes_part(*args[:-1], *work)  # the hinge buffer H: none here


def _batch_controllers(B, schedule, controller, n_wingbeats) -> tuple[list, int]:
    if (schedule is None) == (controller is None):
        raise MfiInputError("give exactly one of schedule (open loop) or controller")
    if schedule is None:
        ctl, N = _controller(None, controller, n_wingbeats)
        return [ctl] * B, N
    U = np.asarray(schedule, dtype=float)
    if U.ndim != 3 or U.shape[0] != B or U.shape[2] != 4:
        raise MfiInputError(f"simulate_batch needs a schedule of shape ({B}, N, 4), got "
                            f"{U.shape}")
    return [Schedule(u) for u in U], U.shape[1]


def _batch_wind(winds, ctls, model, N):
    """Wind tables ``(t0 (K,), dt (K,), v (K, M, 3))`` and the table index of each flight.

    One table for a wind and controller shared by all flights, else one per flight; shorter
    tables are padded with their last row (the value they hold beyond their end anyway).
    """
    if all(w is None for w in winds):
        return (np.zeros(1), np.ones(1), np.zeros((1, 0, 3))), np.zeros(len(winds), np.int64)
    shared = all(w is winds[0] for w in winds) and all(c is ctls[0] for c in ctls)
    pairs = [(winds[0], ctls[0])] if shared else list(zip(winds, ctls, strict=True))
    tabs = [_wind_table(w, c, model, N) for w, c in pairs]
    v = np.zeros((len(tabs), max(t.v_w.shape[0] for t in tabs), 3))
    for i, t in enumerate(tabs):
        m = t.v_w.shape[0]
        if m:
            v[i, :m], v[i, m:] = t.v_w, t.v_w[-1]
    index = np.zeros(len(winds), np.int64) if shared else np.arange(len(winds))
    return (np.array([t.t0_s for t in tabs]), np.array([t.dt_s for t in tabs]), v), index


def _batch_impulses(imps) -> np.ndarray:
    packed = [pack_impulses(i) for i in imps]
    E = max(p.shape[0] for p in packed)
    out = np.full((len(imps), E, IMPULSE_COLUMNS), np.inf)
    for b, p in enumerate(packed):
        out[b, :len(p)] = p
    return out


def _stack(recs: list[FlightRecord], N: int) -> BatchRecord:
    """Flight records padded into a :class:`BatchRecord`."""
    B = len(recs)
    X, U = np.zeros((B, N + 1, STATE_SIZE)), np.zeros((B, N, 4))
    W, T = np.zeros((B, N, 6)), np.zeros((B, N + 1))
    H = None if recs[0].hinge is None else np.zeros((B, N + 1, HINGE_SIZE))
    for b, r in enumerate(recs):
        k = r.wingbeats
        if H is not None:
            H[b, :k + 1], H[b, k + 1:] = r.hinge, r.hinge[-1]
        X[b, :k + 1], X[b, k + 1:] = r.states, r.states[-1]
        T[b, :k + 1], T[b, k + 1:] = r.t_s, r.t_s[-1]
        U[b, :k], W[b, :k] = r.params, r.mean_wrench_b
    return BatchRecord(t_s=T, states=X, params=U, mean_wrench_b=W,
                       wingbeats=np.array([r.wingbeats for r in recs], dtype=np.int64),
                       status=[r.status for r in recs],
                       status_detail=[r.status_detail for r in recs], hinge=H)
