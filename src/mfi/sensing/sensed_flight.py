"""The compiled sensed flight: sensors, EKF, controller law and wingbeat kernel in one loop.

:func:`fly_one` is :func:`mfi.sim.flight._fly_python` with a measurement path, in numba: at
each wingbeat boundary the sensors take their samples on their clocks from the within-wingbeat
record of the wingbeat just flown (linear interpolation between the RK4 step boundaries, the
quaternion renormalised; the specific force the recorded aerodynamic force over the mass), the
EKF (:mod:`mfi.sensing.compiled_ekf`) processes them, the compiled controller law
(:func:`mfi.control.laws.law_update`) gives the parameters, and
:func:`mfi.sim.kernel.wingbeat_kernel` flies the wingbeat.  :func:`fly_batch` flies many
flights over the cores (``prange``).  The noise streams are drawn in Python beforehand
(:func:`mfi.sensing.compiled.draw_noise`).

A flight whose buffers turn out too small (a wingbeat slower than the controller's lower
frequency limit, which the buffers are sized from) ends with the code :data:`FALLBACK`, and the
caller flies it again through the Python loop: the result is the same either way.

:func:`simulate_compiled` is what :func:`mfi.sim.simulate` calls (through
:mod:`mfi.sim.sensed`); :func:`sensed_batch` is what the sensed Monte Carlo calls.
``mfi.sim.sensed.USE_COMPILED_SENSING = False`` forces the Python path.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from mfi.control.laws import law_update
from mfi.control.protocol import compiled_law
from mfi.jit import njit, prange
from mfi.sensing.compiled import (
    CH_READING,
    COMPILED_ESTIMATORS,
    CP,
    LINE_WIDTH,
    N_MEM,
    PR_TRIM,
    SP,
    draw_noise,
    noise_per_sample,
    pack_sensor,
    sensor_measure,
)
from mfi.sensing.compiled_ekf import (
    N_ERR0,
    Y_WIDTH,
    compose,
    deviation,
    initial_guess,
    interp_inputs,
    measure,
    predict,
    smooth,
    wingbeat_table,
)
from mfi.sim import sensed as hook
from mfi.sim import simulate
from mfi.sim.flight import _buffers, _detail, _record
from mfi.sim.kernel import is_extended, wingbeat_kernel
from mfi.sim.record import Samples
from mfi.sim.status import FlightStatus, envelope_code, params_valid
from mfi.slots import I_HINGE, I_MASS, N_STATE

__all__ = ["FALLBACK", "SensedPlan", "plan", "fly_one", "fly_batch", "simulate_compiled",
           "sensed_batch"]

#: status code of a compiled flight that must be flown again in Python (buffers too small)
FALLBACK = -1
_INVALID = int(FlightStatus.INVALID_PARAMS)


class SensedPlan(NamedTuple):
    """Everything constant of a sensed flight's compiled form (see :func:`plan`)."""

    skind: np.ndarray      # (ns,) sensor kinds
    spar: np.ndarray       # (ns, N_SP) sensor parameters
    sizes: tuple           # sample size of each sensor
    per_sample: tuple      # standard normals per sample of each sensor
    totals: tuple          # samples of each sensor a flight may take at most
    mb: int                # samples of one sensor at one boundary at most
    dcap: int              # delay-line entries at most
    proc: np.ndarray
    wr: np.ndarray
    orbit: np.ndarray
    Qc: np.ndarray
    prior: np.ndarray
    chan: np.ndarray
    init_iterations: int
    max_latency_s: float
    Pk: np.ndarray
    span_k: np.ndarray
    n_k: int
    wb_cap: int
    ev_cap: int


def plan(model, controller, sensors, estimator, N: int) -> SensedPlan | None:
    """The compiled form of a sensed flight of ``N`` wingbeats, or None where some part has
    none (a sensor or estimator not in the registries of :mod:`mfi.sensing.compiled`, a
    controller without a compiled law or frequency limits, a hinged or extended model)."""
    if compiled_law(controller) is None or bool(is_extended(model.packed)):
        return None
    if float(model.packed[I_HINGE]) != 0.0:
        return None
    f_lo, f_hi = (float(np.asarray(getattr(controller, a, np.full(4, np.nan)))[3])
                  for a in ("lo", "hi"))
    if not (math.isfinite(f_lo) and math.isfinite(f_hi) and 0 < f_lo <= f_hi):
        return None
    packs = [pack_sensor(s) for s in sensors]
    if any(p is None for p in packs):
        return None
    est_pack = COMPILED_ESTIMATORS.get(type(estimator))
    ep = None if est_pack is None else est_pack(estimator, sensors)
    if ep is None or ep.n != model.numerics.steps_per_wingbeat:
        return None
    skind = np.array([p[0] for p in packs], dtype=np.int64)
    spar = np.ascontiguousarray(np.stack([p[1] for p in packs]))
    rates = [float(p[1][SP.RATE]) for p in packs]
    mb = max(1 if r == 0 else int(r / f_lo) + 2 for r in rates)
    totals = tuple(N + 1 if r == 0 else int(r * (N + 1) / f_lo) + 2 for r in rates)
    wb_cap = int(ep.max_latency_s * f_hi) + 3
    ev_cap = (wb_cap + 2) * mb * max(1, ep.chan.shape[0])
    return SensedPlan(skind, spar, tuple(int(p[1][SP.SIZE]) for p in packs),
                      tuple(noise_per_sample(k, p) for k, p in packs), totals, mb,
                      int(max(p[1][SP.DCAP] for p in packs)), ep.proc, ep.wrench, ep.orbit,
                      ep.Qc, ep.prior, ep.chan, ep.init_iterations, ep.max_latency_s,
                      ep.model_packed, ep.span, ep.n, wb_cap, ev_cap)


# -- the EKF's update at a boundary ------------------------------------------------------------

@njit(cache=True)
def _undo_lowpass(ch, c, lok, lt, ly, t, y, yo):
    """``undo_lowpass`` of channel ``c``: the usable reading into ``yo``; returns its noise
    variance factor, or -1.0 if nothing in it can be used."""
    size = int(ch[CP.SIZE])
    finite, anyf = True, False
    for i in range(size):
        if math.isfinite(y[i]):
            anyf = True
        else:
            finite = False
    for i in range(size):
        yo[i] = y[i]
    if not finite:
        lok[c] = False
        return 1.0 if (int(ch[CP.KIND]) == CH_READING and anyf) else -1.0
    lp = ch[CP.LP]
    if math.isinf(lp):
        lok[c] = False
        return 1.0
    if not lok[c]:
        lok[c], lt[c] = True, t
        for i in range(size):
            ly[c, i] = y[i]
        return 1.0
    rate = ch[CP.RATE]
    dt = 1.0 / rate if rate > 0 else t - lt[c]
    a = math.exp(-2 * math.pi * lp * dt)
    for i in range(size):
        yo[i] = (y[i] - a * ly[c, i]) / (1.0 - a)
        ly[c, i] = y[i]
    lt[c] = t
    return (1.0 + a * a) / (1.0 - a) ** 2


@njit(cache=True)
def _run_dev(phi, table, prev, has_prev, out):
    """``_Run.deviation``: ``phi < 0`` reads the previous wingbeat's table where there is one."""
    if phi < -1e-9 and has_prev:
        deviation(phi + 1.0, prev, out)
    else:
        deviation(phi, table, out)


@njit(cache=True)
def _delayed_dev(ch, tau, t_wb, f, t_start, table, prev, has_prev, out):
    """``_Run.delayed_deviation`` of a sample of channel ``ch`` whose inputs were taken at
    ``tau``."""
    rate, lat = ch[CP.RATE], ch[CP.LAT]
    if lat <= 0.0 or rate <= 0.0:
        _run_dev((tau - t_wb) * f if tau > t_start else 0.0, table, prev, has_prev, out)
        return
    m = math.floor(tau * rate + 1e-9)
    ta, w = m / rate, min(max(tau * rate - m, 0.0), 1.0)
    _run_dev((ta - t_wb) * f if ta > t_start else 0.0, table, prev, has_prev, out)
    if w < 1e-9:
        return
    tb = (m + 1) / rate
    db = np.empty(12)
    _run_dev((tb - t_wb) * f if tb > t_start else 0.0, table, prev, has_prev, db)
    for i in range(12):
        out[i] = (1.0 - w) * out[i] + w * db[i]


@njit(cache=True)
def _pass(proc, wr, Qc, orbit, chan, skind, spar, x, b, Pm, lok, lt, ly, t_wb, u, table, prev,
          has_prev, ev_tau, ev_ch, ev_t, ev_y, e0, e1, t_end, t_start, x_hat, F, work):
    """``ExtendedKalmanFilter._pass``: one wingbeat from the state ``(x, b, Pm, last)`` (in
    place, re-based on the next wingbeat's phase 0 at the end) with the events ``e0 .. e1``;
    the full state at ``t_end`` into ``x_hat``."""
    f = u[3]
    t = t_wb
    dev = np.empty(12)
    yo = np.empty(Y_WIDTH)
    for e in range(e0, e1):
        tau = ev_tau[e]
        tt = max(tau, t_wb)
        if tt - t > 0.0:
            predict(proc, wr, Qc, x, u, True, Pm, tt - t, F, work)
            t = tt
        c = ev_ch[e]
        ch = chan[c]
        gain = _undo_lowpass(ch, c, lok, lt, ly, ev_t[e], ev_y[e], yo)
        if gain < 0.0:
            continue
        _delayed_dev(ch, tau, t_wb, f, t_start, table, prev, has_prev, dev)
        measure(proc, wr, ch, skind, spar, x, b, Pm, dev, yo, gain, 1)
    if t_end - t > 0.0:
        predict(proc, wr, Qc, x, u, True, Pm, t_end - t, F, work)
    deviation(1.0, table, dev)
    compose(x, dev, x_hat)
    deviation(0.0, orbit, dev)
    smooth(x_hat, dev, x)


@njit(cache=True)
def _sort_events(ev_tau, ev_ch, ev_t, ev_y, n):
    """Sort the first ``n`` events by (tau, channel, arrival), in place (insertion sort)."""
    for i in range(1, n):
        j = i
        while j > 0:
            a, b = j - 1, j
            less = (ev_tau[b] < ev_tau[a] or (ev_tau[b] == ev_tau[a] and (
                ev_ch[b] < ev_ch[a] or (ev_ch[b] == ev_ch[a] and ev_t[b] < ev_t[a]))))
            if not less:
                break
            ev_tau[a], ev_tau[b] = ev_tau[b], ev_tau[a]
            ev_ch[a], ev_ch[b] = ev_ch[b], ev_ch[a]
            ev_t[a], ev_t[b] = ev_t[b], ev_t[a]
            for k in range(ev_y.shape[1]):
                ev_y[a, k], ev_y[b, k] = ev_y[b, k], ev_y[a, k]
            j -= 1


@njit(cache=True)
def _first_prefix(ev_tau, e0, n, t_end):
    """The first event index in ``e0 .. n`` whose tau is beyond ``t_end``."""
    e = e0
    while e < n and ev_tau[e] <= t_end:
        e += 1
    return e


# -- one flight ----------------------------------------------------------------------------------

@njit(cache=True)
def fly_one(P, span, n, wt0, wdt, wind, imp, kind, cdata, c, x0, N, skind, spar, noise, mb,
            dcap, proc, wr, orbit, Qc, prior, chan, init_iterations, max_latency, Pk, span_k,
            n_k, wb_cap, ev_cap, X, U, W, T, Xhat, Xf, Wf, rec_t, rec_y, rec_n):
    """One sensed flight (module docstring); returns ``(done, code)``.

    ``P`` (N_PACKED,) the flight's physics, ``span``, ``n`` its span table and RK4 steps;
    ``wt0, wdt, wind`` its wind table; ``imp`` (E, 7) its impulses; ``kind, cdata, c`` the
    controller law's code, data and memory (in place).  ``skind, spar, noise`` the sensors and
    their noise streams (ns, L); the EKF's arrays of :class:`mfi.sensing.compiled.EKFPack`;
    ``mb, dcap, wb_cap, ev_cap`` buffer sizes.  Outputs ``X`` (N + 1, 13), ``U``, ``W``, ``T``,
    ``Xhat`` (N, 13); ``Xf``, ``Wf`` (N, n + 1, .) the within-wingbeat record or (N, 0, .);
    ``rec_t`` (ns, M), ``rec_y`` (ns, M, Y_WIDTH) every sample and ``rec_n`` (N + 1, ns) the
    samples taken before each boundary, or ``M = 0`` for none.  ``code`` is a
    :class:`~mfi.sim.status.FlightStatus` code or :data:`FALLBACK`.
    """
    ns, nc = skind.shape[0], chan.shape[0]
    n_err = Qc.shape[0]
    nb = n_err - N_ERR0
    mass = P[I_MASS]
    record = Xf.shape[1] > 0
    keep = rec_t.shape[1] > 0
    # flight work arrays
    scratch, kw, xt = np.empty((2, 3, 6)), np.empty((4, N_STATE)), np.empty(N_STATE)
    xf, wf = np.empty((n + 1, N_STATE)), np.empty((n + 1, 6))
    kx, kwr = np.empty((n_k + 1, N_STATE)), np.empty((n_k + 1, 6))
    c_next = np.empty(c.shape[0])
    smem = np.zeros((ns, N_MEM))
    lines = np.zeros((ns, dcap, LINE_WIDTH))
    cursor = np.zeros(ns, dtype=np.int64)
    next_m = np.zeros(ns, dtype=np.int64)
    n_rec = np.zeros(ns, dtype=np.int64)
    bt = np.zeros((ns, mb))
    by = np.zeros((ns, mb, Y_WIDTH))
    bn = np.zeros(ns, dtype=np.int64)
    swork = np.empty(40)
    xm, am, a_end = np.empty(N_STATE), np.empty(3), np.zeros(3)
    # the EKF: working (provisional) state W and the lag's final state L
    Wx, Wb, WP = np.empty(13), np.zeros(nb), np.zeros((n_err, n_err))
    Wlok, Wlt, Wly = np.zeros(nc, dtype=np.bool_), np.zeros(nc), np.zeros((nc, Y_WIDTH))
    Lx, Lb, LP = np.empty(13), np.zeros(nb), np.zeros((n_err, n_err))
    Llok, Llt, Lly = np.zeros(nc, dtype=np.bool_), np.zeros(nc), np.zeros((nc, Y_WIDTH))
    lag_prev = np.zeros((n_k + 1, 12))
    has_prev = False
    wb_t, wb_u = np.zeros(wb_cap), np.zeros((wb_cap, 4))
    wb_tab = np.zeros((wb_cap, n_k + 1, 12))
    n_wb = 0
    ev_tau, ev_t = np.zeros(ev_cap), np.zeros(ev_cap)
    ev_ch = np.zeros(ev_cap, dtype=np.int64)
    ev_y = np.zeros((ev_cap, Y_WIDTH))
    n_ev = 0  # pending events are ev[0 .. n_ev)
    F = np.zeros((n_err, n_err))
    work = np.zeros((3, n_err, n_err))
    dev0, dev = np.empty(12), np.empty(12)
    deviation(0.0, orbit, dev0)
    x_hat, xs = np.empty(13), np.empty(13)
    yo = np.empty(Y_WIDTH)
    t_start, e_ts = 0.0, 0.0
    for i in range(N_STATE):
        X[0, i] = x0[i]
    T[0] = 0.0
    code = envelope_code(X[0])
    done = 0
    i_imp = 0
    if keep:
        for s in range(ns):
            rec_n[0, s] = 0
    while code == 0 and done < N:
        j = done
        t = T[j]
        # -- the sensors' samples of (T[j-1], T[j]]
        if j > 0:
            for i in range(3):
                a_end[i] = wf[n, i] / mass
        for s in range(ns):
            bn[s] = 0
            rate = spar[s, SP.RATE]
            if rate == 0.0:
                k = sensor_measure(skind[s], spar[s], t, X[j], a_end, smem[s], lines[s],
                                   noise[s], cursor[s], by[s, 0], swork)
                if k < 0:
                    return done, FALLBACK
                cursor[s] = k
                bt[s, 0] = t
                bn[s] = 1
            else:
                while next_m[s] / rate <= t:
                    tm = next_m[s] / rate
                    if bn[s] >= mb:
                        return done, FALLBACK
                    if j == 0:
                        xm[:] = X[0]
                        am[:] = 0.0
                    else:
                        interp_inputs(tm, T[j - 1], U[j - 1, 3], n, xf, wf, mass, xm, am)
                    k = sensor_measure(skind[s], spar[s], tm, xm, am, smem[s], lines[s],
                                       noise[s], cursor[s], by[s, bn[s]], swork)
                    if k < 0:
                        return done, FALLBACK
                    cursor[s] = k
                    bt[s, bn[s]] = tm
                    bn[s] += 1
                    next_m[s] += 1
            if keep:
                if n_rec[s] + bn[s] > rec_t.shape[1]:
                    return done, FALLBACK
                for q in range(bn[s]):
                    rec_t[s, n_rec[s]] = bt[s, q]
                    rec_y[s, n_rec[s]] = by[s, q]
                    n_rec[s] += 1
                rec_n[j + 1, s] = n_rec[s]
        # -- the new events, after the pending ones
        for ci in range(nc):
            s = int(chan[ci, CP.SENSOR])
            for q in range(bn[s]):
                if n_ev >= ev_cap:
                    return done, FALLBACK
                ev_tau[n_ev] = max(bt[s, q] - chan[ci, CP.LAT], t_start if j > 0 else t)
                ev_ch[n_ev] = ci
                ev_t[n_ev] = bt[s, q]
                ev_y[n_ev] = by[s, q]
                n_ev += 1
        _sort_events(ev_tau, ev_ch, ev_t, ev_y, n_ev)
        if j == 0:
            # -- ExtendedKalmanFilter._first
            t_start = t
            first_ok = np.zeros(nc, dtype=np.bool_)
            first_y = np.zeros((nc, Y_WIDTH))
            for ci in range(nc):
                s = int(chan[ci, CP.SENSOR])
                if bn[s] > 0:
                    ok = True
                    for i in range(int(chan[ci, CP.SIZE])):
                        if not math.isfinite(by[s, 0, i]):
                            ok = False
                    first_ok[ci] = ok
                    first_y[ci] = by[s, 0]
            initial_guess(chan, first_ok, first_y, xs)
            smooth(xs, dev0, Wx)
            Wb[:] = 0.0
            WP[:, :] = 0.0
            for i in range(n_err):
                WP[i, i] = prior[i]
            Wlok[:] = False
            f_trim = proc[PR_TRIM + 3]
            for e in range(n_ev):
                ch = chan[ev_ch[e]]
                gain = _undo_lowpass(ch, ev_ch[e], Wlok, Wlt, Wly, ev_t[e], ev_y[e], yo)
                if gain < 0.0:
                    continue
                _delayed_dev(ch, ev_tau[e], t, f_trim, t_start, orbit, orbit, False, dev)
                measure(proc, wr, ch, skind, spar, Wx, Wb, WP, dev, yo, gain, init_iterations)
            compose(Wx, dev0, x_hat)
            smooth(x_hat, dev0, Wx)
            Lx[:], Lb[:], LP[:, :] = Wx, Wb, WP
            Llok[:], Llt[:], Lly[:, :] = Wlok, Wlt, Wly
            n_ev = 0
            n_wb = 0
            has_prev = False
        else:
            # -- ExtendedKalmanFilter.update
            if n_wb >= wb_cap:
                return done, FALLBACK
            compose(Wx, dev0, xs)
            wingbeat_table(proc, wr, orbit, Pk, span_k, n_k, xs, U[j - 1], wb_tab[n_wb], kx,
                           kwr, scratch, kw, xt)
            wb_t[n_wb] = e_ts
            wb_u[n_wb] = U[j - 1]
            n_wb += 1
            horizon = t - max_latency + 1e-12
            e0 = 0
            while n_wb > 0:
                t_end = wb_t[1] if n_wb > 1 else t
                if t_end > horizon:
                    break
                e1 = _first_prefix(ev_tau, e0, n_ev, t_end)
                _pass(proc, wr, Qc, orbit, chan, skind, spar, Lx, Lb, LP, Llok, Llt, Lly,
                      wb_t[0], wb_u[0], wb_tab[0], lag_prev, has_prev, ev_tau, ev_ch, ev_t,
                      ev_y, e0, e1, t_end, t_start, x_hat, F, work)
                lag_prev[:, :] = wb_tab[0]
                has_prev = True
                for q in range(n_wb - 1):
                    wb_t[q] = wb_t[q + 1]
                    wb_u[q] = wb_u[q + 1]
                    wb_tab[q] = wb_tab[q + 1]
                n_wb -= 1
                e0 = e1
            Wx[:], Wb[:], WP[:, :] = Lx, Lb, LP
            Wlok[:], Wlt[:], Wly[:, :] = Llok, Llt, Lly
            ep = e0
            for q in range(n_wb):
                t_end = wb_t[q + 1] if q + 1 < n_wb else t
                e1 = _first_prefix(ev_tau, ep, n_ev, t_end)
                if q == 0:
                    _pass(proc, wr, Qc, orbit, chan, skind, spar, Wx, Wb, WP, Wlok, Wlt, Wly,
                          wb_t[q], wb_u[q], wb_tab[q], lag_prev, has_prev, ev_tau, ev_ch,
                          ev_t, ev_y, ep, e1, t_end, t_start, x_hat, F, work)
                else:
                    _pass(proc, wr, Qc, orbit, chan, skind, spar, Wx, Wb, WP, Wlok, Wlt, Wly,
                          wb_t[q], wb_u[q], wb_tab[q], wb_tab[q - 1], True, ev_tau, ev_ch,
                          ev_t, ev_y, ep, e1, t_end, t_start, x_hat, F, work)
                ep = e1
            # the events not final yet stay pending, moved to the front
            m = n_ev - e0
            for q in range(m):
                ev_tau[q], ev_ch[q], ev_t[q] = ev_tau[e0 + q], ev_ch[e0 + q], ev_t[e0 + q]
                ev_y[q] = ev_y[e0 + q]
            n_ev = m
        e_ts = t
        for i in range(N_STATE):
            Xhat[j, i] = x_hat[i]
        # -- the controller and the wingbeat
        law_update(kind, Xhat[j], c, cdata, U[j], c_next)
        if not params_valid(U[j]):
            code = _INVALID
            break
        for i in range(c.shape[0]):
            c[i] = c_next[i]
        i_imp = wingbeat_kernel(X[j], U[j], P, span, n, T[j], wt0, wdt, wind, imp, i_imp,
                                X[j + 1], W[j], xf, wf, scratch, kw, xt)
        if record:
            Xf[j] = xf
            Wf[j] = wf
        T[j + 1] = T[j] + 1.0 / U[j, 3]
        code = envelope_code(X[j + 1])
        if code == 0:
            done = j + 1
    return done, code


@njit(cache=True, parallel=True)
def fly_batch(P, span, n, imp, kind, cdata, c, X0, N, skind, spar, noise, mb, dcap, proc, wr,
              orbit, Qc, prior, chan, init_iterations, max_latency, Pk, span_k, n_k, wb_cap,
              ev_cap, X, U, W, T, Xhat, done, code):
    """:func:`fly_one` for ``B`` flights in still air over the cores: ``P`` (B, N_PACKED),
    ``imp`` (B, E, 7), ``c`` (B, C) in place, ``X0`` (B, 13), ``noise`` (B, ns, L); outputs
    ``X`` (B, N + 1, 13), ``U``, ``W``, ``T``, ``Xhat``, ``done`` (B,), ``code`` (B,)."""
    B = X0.shape[0]
    wind = np.zeros((0, 3))
    for b in prange(B):
        Xf = np.empty((N, 0, N_STATE))
        Wf = np.empty((N, 0, 6))
        rec_t = np.empty((skind.shape[0], 0))
        rec_y = np.empty((skind.shape[0], 0, Y_WIDTH))
        rec_n = np.empty((N + 1, skind.shape[0]), dtype=np.int64)
        d, s = fly_one(P[b], span, n, 0.0, 1.0, wind, imp[b], kind, cdata, c[b], X0[b], N,
                       skind, spar, noise[b], mb, dcap, proc, wr, orbit, Qc, prior, chan,
                       init_iterations, max_latency, Pk, span_k, n_k, wb_cap, ev_cap, X[b],
                       U[b], W[b], T[b], Xhat[b], Xf, Wf, rec_t, rec_y, rec_n)
        done[b] = d
        code[b] = s


# -- Python side -----------------------------------------------------------------------------------

def _seed_key(seed) -> list | None:
    key = list(seed) if isinstance(seed, tuple | list) else [seed]
    if not key or not all(isinstance(k, int | np.integer) and not isinstance(k, bool) and k >= 0
                          for k in key):
        return None  # the Python path says why, in one line
    return [int(k) for k in key]


def _noise(pl: SensedPlan, key) -> np.ndarray:
    return draw_noise(key, len(pl.sizes),
                      [t * k for t, k in zip(pl.totals, pl.per_sample, strict=True)])


def _ekf_args(pl: SensedPlan) -> tuple:
    return (pl.proc, pl.wr, pl.orbit, pl.Qc, pl.prior, pl.chan, pl.init_iterations,
            pl.max_latency_s, pl.Pk, pl.span_k, pl.n_k, pl.wb_cap, pl.ev_cap)


def simulate_compiled(model, P, x0, controller, N, table, imp, sensors, estimator, seed,
                      record_within):
    """The compiled sensed flight as :func:`mfi.sim.flight._fly_python` would fly it (a
    :class:`mfi.sim.FlightRecord`), or None where it has no compiled form (the caller then
    flies the Python loop)."""
    key = _seed_key(seed)
    pl = None if key is None else plan(model, controller, sensors, estimator, N)
    if pl is None or bool(is_extended(P)):
        return None
    law = compiled_law(controller)
    n = model.numerics.steps_per_wingbeat
    X, U, W, T, Xf, Wf = _buffers(N, n, record_within)
    Xhat = np.empty((N, N_STATE))
    ns, M = len(pl.sizes), max(pl.totals)
    rec_t, rec_y = np.zeros((ns, M)), np.zeros((ns, M, Y_WIDTH))
    rec_n = np.zeros((N + 1, ns), dtype=np.int64)
    c = law.c0.copy()
    done, code = fly_one(P, model.span, n, table.t0_s, table.dt_s, table.v_w, imp, law.kind,
                         law.data, c, np.asarray(x0, dtype=float), N, pl.skind, pl.spar,
                         _noise(pl, key), pl.mb, pl.dcap, *_ekf_args(pl), X, U, W, T, Xhat, Xf,
                         Wf, rec_t, rec_y, rec_n)
    if code == FALLBACK:
        return None
    H = np.empty((N + 1, 0))
    rec = _record(model, X, U, W, T, Xf, Wf, done, code, record_within, H)
    meas = {}
    for k, s in enumerate(sensors):
        m = int(rec_n[done, k]) if done > 0 else 0
        meas[s.name] = Samples(rec_t[k, :m].copy(), rec_y[k, :m, :pl.sizes[k]].copy())
    return replace(rec, measurements=meas, estimates=Xhat[:done].copy())


class SensedBatch(NamedTuple):
    """Flights of :func:`sensed_batch`: ``states`` (B, N + 1, 13) and ``t_s`` (B, N + 1)
    padded as :class:`mfi.sim.BatchRecord` pads them, ``ok`` (B,) and ``status_detail``."""

    states: np.ndarray
    t_s: np.ndarray
    ok: list
    status_detail: list


def sensed_batch(model, P, X0, controller, N, sensors, estimator, seeds,
                 group: int = 64) -> SensedBatch | None:
    """Sensed flights in still air without impulses, ``B`` of them over the cores, flight
    ``b`` from ``X0[b]`` with physics ``P[b]`` and noise seed ``seeds[b]``; None where they
    have no compiled form.  Flown in groups of ``group`` flights (their noise streams are
    drawn per group); a flight the compiled loop hands back (:data:`FALLBACK`) is flown by
    :func:`mfi.sim.simulate` in Python."""
    keys = [_seed_key(s) for s in seeds]
    pl = plan(model, controller, sensors, estimator, N)
    if (pl is None or any(k is None for k in keys) or not hook.USE_COMPILED_SENSING
            or any(bool(is_extended(p)) for p in P)):
        return None
    law = compiled_law(controller)
    n = model.numerics.steps_per_wingbeat
    B = X0.shape[0]
    X, T = np.zeros((B, N + 1, N_STATE)), np.zeros((B, N + 1))
    ok, detail = [None] * B, [None] * B
    imp = np.zeros((1, 0, 7))
    for g in range(0, B, group):
        idx = range(g, min(B, g + group))
        b = len(idx)
        noise = np.stack([_noise(pl, keys[i]) for i in idx])
        Xg, Ug = np.zeros((b, N + 1, N_STATE)), np.zeros((b, N, 4))
        Wg, Tg = np.zeros((b, N, 6)), np.zeros((b, N + 1))
        Xh = np.zeros((b, N, N_STATE))
        done, code = np.zeros(b, dtype=np.int64), np.zeros(b, dtype=np.int64)
        c = np.ascontiguousarray(np.tile(law.c0, (b, 1)))
        fly_batch(np.ascontiguousarray(P[g:g + b]), model.span, n, np.repeat(imp, b, axis=0),
                  law.kind, law.data, c, np.ascontiguousarray(X0[g:g + b]), N, pl.skind,
                  pl.spar, noise, pl.mb, pl.dcap, *_ekf_args(pl), Xg, Ug, Wg, Tg, Xh, done,
                  code)
        for q, i in enumerate(idx):
            if code[q] == FALLBACK:
                with hook.python_path():
                    rec = simulate(model, X0[i], controller=controller, n_wingbeats=N,
                                   packed=P[i], sensors=sensors, estimator=estimator,
                                   seed=seeds[i])
                k = rec.wingbeats
                X[i, :k + 1], X[i, k + 1:] = rec.states, rec.states[-1]
                T[i, :k + 1], T[i, k + 1:] = rec.t_s, rec.t_s[-1]
                ok[i], detail[i] = rec.status.ok, rec.status_detail
                continue
            k = int(done[q])
            X[i, :k + 1], X[i, k + 1:] = Xg[q, :k + 1], Xg[q, k]
            T[i, :k + 1], T[i, k + 1:] = Tg[q, :k + 1], Tg[q, k]
            st, text = _detail(int(code[q]), Ug[q, k] if k < N else Ug[q, :0])
            ok[i], detail[i] = st.ok, text
    return SensedBatch(X, T, ok, detail)


hook.register(simulate_compiled)
