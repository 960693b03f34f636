"""Integrator and span quadrature: measured convergence, and the default numerics' error."""

from dataclasses import replace

import numpy as np
import pytest

from mfi.body import hover_state
from mfi.model import AeroTerms, Numerics
from mfi.sim import simulate

BLOCKS = (slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13))
X0 = hover_state((1e-3, 2e-3, -1e-3), (0.3, -0.2, 0.5), (0.1, -0.2, 0.05), (3.0, -2.0, 1.0))
U = np.array([[0.5, -0.3, 0.6, 135.0], [-0.4, 0.8, -0.7, 125.0], [0.1, 0.2, -0.3, 130.0]])


def _run(model, steps, stations):
    return simulate(replace(model, numerics=Numerics(steps, stations)), X0, U).states


def _relative_error(X, ref):
    """Largest error of a state block over the size of that block's change in a wingbeat."""
    return max(np.linalg.norm(X[k + 1, b] - ref[k + 1, b]) / np.linalg.norm(ref[k + 1, b] -
               ref[k, b]) for k in range(len(ref) - 1) for b in BLOCKS)


@pytest.fixture(scope="module")
def fine(model):
    return _run(model, 1024, 32)


def test_rk4_is_fourth_order_on_smooth_dynamics(model):
    """Torque-free tumbling in gravity (all terms off) is smooth: RK4 shows order 4."""
    vac = replace(model, terms=AeroTerms(False, False, False))
    x0 = hover_state(attitude_rad=(0.3, -0.5, 1.0), omega_b_radps=(400.0, 250.0, -300.0))
    sched = np.tile([0.0, 0.0, 0.0, 130.0], (3, 1))
    run = [simulate(replace(vac, numerics=Numerics(n, 1)), x0, sched).states for n in
           (8, 16, 32, 512)]
    errs = np.array([np.abs(X - run[-1]).max() for X in run[:-1]])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders > 3.7), (errs, orders)


def test_rk4_converges_on_flapping_flight_with_measured_order(model, fine):
    """With aerodynamics the order drops to about 2: the lift coefficient jumps where the
    normal velocity u_n of an element changes sign (C_L(0) != 0) and the coefficients have kinks
    in the angle of attack, so the forcing is not smooth within a wingbeat."""
    errs = np.array([np.abs(_run(model, n, 32) - fine).max() for n in (16, 32, 64)])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders > 1.8), (errs, orders)


def test_span_quadrature_converges(model, fine):
    errs = [np.abs(_run(model, 1024, m) - fine).max() for m in (4, 8, 16)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 1e-2 * errs[0]


def test_default_numerics_error_below_1e_3_of_state_change(model, fine):
    d = model.numerics
    assert _relative_error(_run(model, d.steps_per_wingbeat, d.span_stations), fine) < 1e-3
