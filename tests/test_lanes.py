"""The lane-vectorised batch kernel (mfi.sim.lanes) against the scalar batch kernel, and the error
bounds of its polynomial approximations (mfi.aero.approx)."""

import math

import numpy as np
import pytest

from mfi.aero.approx import (
    SIN_COS_MAX_RAD,
    atan2_pos_array,
    coefficients_array,
    sin_cos_array,
)
from mfi.body import hover_state
from mfi.control.protocol import compiled_law
from mfi.control.schedule import Schedule
from mfi.disturbances.gust import OneMinusCosineGust
from mfi.disturbances.impacts import Impulse
from mfi.experiments.montecarlo_flights import draw_flight, setup
from mfi.experiments.montecarlo_spec import MonteCarloSpec
from mfi.sim import simulate_batch
from mfi.sim.kernel import batch_part, batch_start
from mfi.sim.lanes import LANES, lane_work, lanes_eligible, lanes_part
from mfi.sim.status import FlightStatus
from mfi.slots import I_HINGE

LD = np.longdouble  # 64-bit mantissa on x86: the references below are good to ~1e-19
TOL = 1e-9  # the bound on the difference to the scalar kernel, relative


def _rel(a, b):
    """Largest ``|a - b|`` over each flight and component, relative to that component's largest
    ``|a|`` over the flight (arrays (B, N, k))."""
    scale = np.maximum(np.abs(a).max(axis=1, keepdims=True), 1e-300)
    return float((np.abs(a - b) / scale).max())


def _both(model, X0, **kw):
    old = simulate_batch(model, X0, lanes=False, **kw)
    new = simulate_batch(model, X0, lanes=True, **kw)
    return old, new


def _assert_same(old, new):
    np.testing.assert_array_equal(new.wingbeats, old.wingbeats)
    assert new.status == old.status
    assert new.status_detail == old.status_detail
    for name in ("states", "params", "mean_wrench_b", "t_s"):
        a, b = getattr(old, name), getattr(new, name)
        if a.ndim == 2:
            a, b = a[..., None], b[..., None]
        assert _rel(a, b) <= TOL, (name, _rel(a, b))


def _monte_carlo(controller, kinematics, B, N, seed=3):
    spec = MonteCarloSpec(n=B, seed=seed, mass_error_pct=10.0, inertia_error_pct=10.0,
                          wingbeats=N, controller=controller, kinematics=kinematics)
    ctl, model = setup(spec)
    draws = [draw_flight(spec, i) for i in range(B)]
    X0 = np.array([d[0] for d in draws])
    P = model.perturbed_packed(np.array([d[1] for d in draws]), np.array([d[2] for d in draws]))
    return ctl, model, X0, P


# ---------------------------------------------------------------- approximations


def test_atan2_pos_error_bound():
    # angles over [0, pi/2] with magnitudes over six decades, and the axes
    theta = np.linspace(0.0, 0.5 * np.pi, 400_001)
    rho = 10.0 ** np.random.default_rng(0).uniform(-3, 3, theta.size)
    y, x = rho * np.sin(theta), rho * np.cos(theta)
    y[-1], x[-1] = 1.0, 0.0
    out = np.empty_like(x)
    atan2_pos_array(y, x, out)
    ref = np.arctan2(y.astype(LD), x.astype(LD))
    ulp = np.spacing(np.abs(ref).astype(float)).clip(min=np.finfo(float).tiny)
    err_ulp = float((np.abs(out - ref) / ulp).max())
    assert err_ulp <= 2.5, err_ulp  # measured 1.9 ulp
    assert out[-1] == 0.5 * np.pi
    assert float(np.abs(out - ref).max()) <= 3e-16


def test_force_coefficients_error_bound():
    a = np.linspace(0.0, 0.5 * np.pi, 1_000_001)
    cl, cd = np.empty_like(a), np.empty_like(a)
    coefficients_array(a, cl, cd)
    aL, deg = a.astype(LD), LD(np.pi) / 180
    cl_ref = LD("0.225") + LD("1.58") * np.sin(LD("2.13") * aL - LD("7.20") * deg)
    cd_ref = LD("1.92") - LD("1.55") * np.cos(LD("2.04") * aL - LD("9.82") * deg)
    # the library formula of mfi.aero.kernels in doubles, for scale
    cl_lib = 0.225 + 1.58 * np.sin(2.13 * a - 7.20 * math.pi / 180)
    cd_lib = 1.92 - 1.55 * np.cos(2.04 * a - 9.82 * math.pi / 180)
    for approx, ref, lib in ((cl, cl_ref, cl_lib), (cd, cd_ref, cd_lib)):
        err = float(np.abs(approx - ref).max())
        assert err <= 1.0e-15, err  # measured 8.0e-16 (c_L), 6.8e-16 (c_D)
        assert err <= 1.5 * float(np.abs(lib - ref).max())  # as close as libm's formula


@pytest.mark.parametrize("bound", [4.0, 1.0e3, SIN_COS_MAX_RAD])
def test_sin_cos_error_bound(bound):
    x = np.linspace(-bound, bound, 400_001)
    s, c = np.empty_like(x), np.empty_like(x)
    sin_cos_array(x, s, c)
    xL = x.astype(LD)
    assert float(np.abs(s - np.sin(xL)).max()) <= 2.5e-16  # measured 1.2e-16 on [-1e3, 1e3]
    assert float(np.abs(c - np.cos(xL)).max()) <= 2.5e-16


# ---------------------------------------------------------------- the kernel


@pytest.mark.parametrize(("controller", "kinematics", "B", "N"), [
    ("lqr", "stroke", 20, 50),
    ("lqr", "antisymmetric", 13, 40),
    ("lqr", "paper", 11, 40),
    ("large-basin", None, 9, 40),
])
def test_lanes_equal_scalar_batch(controller, kinematics, B, N):
    ctl, model, X0, P = _monte_carlo(controller, kinematics, B, N)
    assert B % LANES != 0 and lanes_eligible(P)
    old, new = _both(model, X0, controller=ctl, n_wingbeats=N, packed=P)
    _assert_same(old, new)
    assert np.any(old.states[:, -1] != old.states[:, 0])


def _fly_kernels(model, X0, P, rows, imp, part):
    """Both part kernels on the open-loop rows (B, N, 4) (NaN rows allowed: the kernels'
    schedule law stops a flight there as invalid) with the packed impulses ``imp`` (B, E, 7),
    in parts of ``part`` wingbeats."""
    B, N = rows.shape[:2]
    kind = compiled_law(Schedule(rows[0, :1])).kind
    cdata = np.ascontiguousarray(rows.reshape(B, -1))
    n = model.numerics.steps_per_wingbeat
    wt0, wdt, v_w = np.zeros(1), np.ones(1), np.zeros((1, 0, 3))
    index = np.zeros(B, dtype=np.int64)
    runs = []
    for lanes in (False, True):
        c, cur = np.zeros((B, 1)), np.zeros(B, dtype=np.int64)
        X, U, W, T = (np.zeros((B, N + 1, 13)), np.zeros((B, N, 4)), np.zeros((B, N, 6)),
                      np.zeros((B, N + 1)))
        done, status = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
        batch_start(X0, X, T, done, status)
        work = lane_work(B, 1, n)
        for j in range(0, N, part):
            args = (P, model.span, n, kind, cdata, c, wt0, wdt, v_w, index, imp, cur, j,
                    min(N, j + part), X, U, W, T, done, status)
            if lanes:
                lanes_part(*args, *work)
            else:
                batch_part(*args, np.zeros((B, N + 1, 0)))
        runs.append((done, status, X, U, W, T, cur))
    return runs


def test_lanes_flights_ending_at_different_wingbeats():
    """Flights that go invalid or diverge at different wingbeats, in blocks and parts."""
    B, N = 19, 30
    ctl, model, X0, P = _monte_carlo("lqr", None, B, N)
    rows = np.tile(ctl.trim_params, (B, N, 1))
    for b, j in enumerate([3, 7, 12, 20, 26]):  # invalid parameters at these wingbeats
        rows[b, j] = np.nan if b % 2 else (0.0, 0.0, 0.0, -1.0)
    rows[5:10, :, 0] += np.array([0.05, 0.1, 0.15, 0.2, 0.25])[:, None]  # pitched: diverge
    X0[10:14, 3] = [9.0, 9.5, 9.99, 8.0]  # fast forward: slowed by drag, too far
    X0[17, 3] = 10.5  # too fast at the start
    T = 1.0 / ctl.trim_params[3]
    imp = np.full((B, 2, 7), np.inf)
    imp[:, 0] = [3.3 * T, 0.0, 1e-8, 0.0, 0.0, 0.0, 1e-12]  # a small kick for all
    imp[14, 1] = [9.5 * T, 1.2e-3, 0.0, 0.0, 0.0, 0.0, 0.0]  # +12 m/s: too fast
    imp[15, 1] = [22.3 * T, 0.0, 0.0, -1.1e-3, 0.0, 0.0, 0.0]
    imp[16, 1] = [15.2 * T, 0.0, 0.0, 0.0, 1e-3, 1e-3, 0.0]  # a spin of 1e7 rad/s
    (d0, s0, *old), (d1, s1, *new) = _fly_kernels(model, X0, P, rows, imp, part=7)
    np.testing.assert_array_equal(d1, d0)
    np.testing.assert_array_equal(s1, s0)
    np.testing.assert_array_equal(new[-1], old[-1])  # the impulse cursors
    for b in range(B):
        k = d0[b]
        for a, c, m in zip(old[:-1], new[:-1], (k + 1, k, k, k + 1), strict=True):
            if m:
                a, c = a[b, :m].reshape(m, -1)[None], c[b, :m].reshape(m, -1)[None]
                assert _rel(a, c) <= TOL
        if s0[b] == FlightStatus.INVALID_PARAMS:
            np.testing.assert_array_equal(new[1][b, k], old[1][b, k])  # the invalid set
    codes = set(s0.tolist())
    assert codes >= {FlightStatus.INVALID_PARAMS, FlightStatus.TOO_FAR, FlightStatus.TOO_FAST}
    assert len(set(d0.tolist())) >= 8


def test_lanes_impulses_and_wind():
    ctl, model, X0, P = _monte_carlo("lqr", "stroke", 10, 40)
    T = 1.0 / ctl.trim_params[3]
    imps = [[Impulse(t_s=(3 + b) * T + 0.3 * T, J_w=(2e-6 * b, 0.0, -1e-6),
                     L_b=(0.0, 1e-10 * (b - 5), 0.0)),
             Impulse(t_s=20.5 * T, J_w=(0.0, 1e-6, 0.0))] if b % 3 else [] for b in range(10)]
    gust = OneMinusCosineGust(amplitude_mps=0.5, duration_s=10 * T, t0_s=5 * T, axis="y")
    old, new = _both(model, X0, controller=ctl, n_wingbeats=40, packed=P, wind=gust,
                     impulses=imps)
    _assert_same(old, new)
    calm = simulate_batch(model, X0, controller=ctl, n_wingbeats=40, packed=P)
    assert _rel(calm.states, new.states) > 1e-3  # the gust and the impulses did something


def test_lanes_ineligible_models_keep_the_scalar_kernel(model):
    P = np.tile(model.packed, (3, 1))
    assert lanes_eligible(P)
    P[1, I_HINGE] = 1.0
    assert not lanes_eligible(P)


def test_a_flight_does_not_depend_on_its_lane_or_its_neighbours():
    """Every lane rounds alike, in a time-varying wind too: the same flight in every lane of
    two blocks, and alone, is the same bits (so a Monte Carlo table does not depend on the
    chunking)."""
    from dataclasses import replace

    from mfi.controllers import build_controller
    from mfi.disturbances.wind import WindBase
    from mfi.model import Numerics, default_model

    class Ramp(WindBase):
        def velocity_w(self, t_s, p_w):
            t = np.asarray(t_s, dtype=float)
            return np.column_stack([5.0 * t, 0.0 * t, 2.5 * t])

    ctl, m = build_controller("lqr", default_model())[:2]
    m = replace(m, numerics=Numerics(steps_per_wingbeat=16, span_stations=4))
    x0 = hover_state((0.015, 0.04, -0.02), np.radians((30.0, -45.0, 60.0)))
    wind = Ramp()
    B = LANES + 3
    many = simulate_batch(m, np.tile(x0, (B, 1)), controller=ctl, n_wingbeats=8,
                          wind=[wind] * B)
    alone = simulate_batch(m, x0[None], controller=ctl, n_wingbeats=8, wind=[wind])
    for b in range(B):
        np.testing.assert_array_equal(many.states[b], alone.states[0])
