"""The linearised wingbeat map as a python-control object: its poles are the map's, and
python-control's own ``dlqr`` on it gives the project's LQR gain and closed-loop poles."""

from dataclasses import replace

import control
import numpy as np
import pytest

from mfi.control.lqr import lqr_problem
from mfi.control.statespace import ERROR_STATES, INTEGRATOR_STATES, wingbeat_statespace
from mfi.controllers import build_controller, lqr_weights
from mfi.model import default_model
from mfi.sim.trim import find_trim, linearize


@pytest.fixture(scope="module")
def stroke():
    m = replace(default_model(), kinematics="stroke")
    return m, linearize(m, find_trim(m))


def test_the_state_space_is_the_map_with_named_states_and_a_wingbeat_step(stroke):
    _, lin = stroke
    sys = wingbeat_statespace(lin, "stroke")
    assert sys.isdtime(strict=True) and sys.dt == pytest.approx(1.0 / lin.trim.params[3])
    assert sys.state_labels == list(ERROR_STATES)
    assert sys.input_labels == ["dphi0", "ddPhi", "dkappa", "df"]
    assert np.array_equal(sys.A, lin.A) and np.array_equal(sys.B, lin.B)
    # python-control's poles are the eigenvalues of the map; hover is open-loop unstable
    assert np.allclose(np.sort_complex(control.poles(sys)),
                       np.sort_complex(np.linalg.eigvals(lin.A)))
    assert np.abs(control.poles(sys)).max() > 1.0


@pytest.mark.parametrize("name", ["lqr", "lqr-velocity"])
def test_python_controls_dlqr_gives_the_projects_gain(stroke, name):
    m, lin = stroke
    ctl, _, _ = build_controller(name, m)
    w = replace(lqr_weights("stroke"), position_feedback=(name == "lqr"))
    _, _, Q, R, keep = lqr_problem(lin, w, "stroke")
    sys = wingbeat_statespace(lin, "stroke", integrators=True)
    assert sys.state_labels == list(ERROR_STATES + INTEGRATOR_STATES)
    reduced = control.ss(sys.A[np.ix_(keep, keep)], sys.B[keep], np.eye(len(keep)),
                         np.zeros((len(keep), 4)), dt=sys.dt)
    K, _, E = control.dlqr(reduced, Q, R)
    assert np.allclose(K, ctl.K[:, keep], rtol=1e-8, atol=1e-10 * np.abs(ctl.K).max())
    # the closed loop's poles, as python-control checks place: the design's own
    closed = np.linalg.eigvals(sys.A - sys.B @ ctl.K)
    assert np.allclose(np.sort_complex(closed), np.sort_complex(ctl.poles))
    # dlqr's closed-loop poles are those of the designed states: all 16, or without the four
    # free ones (horizontal position and its integrators) that stay at 1 in velocity hold
    designed = closed if name == "lqr" else closed[np.abs(closed - 1.0) > 1e-9]
    assert len(designed) == len(keep)
    assert np.allclose(np.sort_complex(E), np.sort_complex(designed))
    assert np.abs(E).max() < 1.0
