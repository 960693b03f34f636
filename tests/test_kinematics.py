import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mfi.kinematics import angles, rotation_amplitudes, wing_angles

par = st.floats(-1.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(alpha=par, gamma=par, f=st.floats(50.0, 250.0), phase=st.floats(0.0, 1.0),
       roll=st.sampled_from(["paper", "antisymmetric"]))
def test_derivatives_match_central_differences(alpha, gamma, f, phase, roll):
    ups = rotation_amplitudes(gamma, roll)[0]
    Phi = math.pi / 3
    t = phase / f
    h = 1e-4 / f
    a = np.array(angles(t, f, Phi, alpha, ups))
    ap = np.array(angles(t + h, f, Phi, alpha, ups))
    am = np.array(angles(t - h, f, Phi, alpha, ups))
    for k in (0, 3):  # angle -> rate -> acceleration
        scale = abs(a[k + 1]) + abs(a[k + 2]) * h + 1.0
        assert (ap[k] - am[k]) / (2 * h) == pytest.approx(a[k + 1], abs=1e-6 * scale)
        scale2 = abs(a[k + 2]) + 1.0
        assert (ap[k + 1] - am[k + 1]) / (2 * h) == pytest.approx(a[k + 2], abs=1e-5 * scale2)


@settings(max_examples=40, deadline=None)
@given(p1=st.tuples(par, par, par, st.floats(100.0, 160.0)),
       p2=st.tuples(par, par, par, st.floats(100.0, 160.0)))
def test_angles_continuous_across_wingbeat_boundaries(p1, p2):
    Phi = math.pi / 3
    end = wing_angles(np.array([1.0 / p1[3]]), np.array(p1), Phi)[0]
    start = wing_angles(np.array([0.0]), np.array(p2), Phi)[0]
    # stroke and rotation angles are continuous; both wings start at stroke reversal
    np.testing.assert_allclose(end[:, [0, 3]], start[:, [0, 3]], atol=1e-12)
    np.testing.assert_allclose(start[:, 0], Phi)
    np.testing.assert_allclose(start[:, 3], 0.0, atol=1e-15)


def test_paper_roll_parameterisation_as_printed():
    assert rotation_amplitudes(0.0) == pytest.approx((math.pi / 4, math.pi / 4))
    assert rotation_amplitudes(1.0) == pytest.approx((3 * math.pi / 8, math.pi / 4))
    assert rotation_amplitudes(-0.5) == pytest.approx((math.pi / 4, math.pi / 4 + math.pi / 16))
    assert rotation_amplitudes(0.5, "antisymmetric") == pytest.approx(
        (math.pi / 4 + math.pi / 16, math.pi / 4 - math.pi / 16))
