"""The linearised wingbeat map as a python-control object (``pip install "mfi[analysis]"``).

:func:`wingbeat_statespace` turns a :class:`~mfi.control.linearization.Linearization` (the map
``e_{k+1} = A e_k + B (u_k - u*)`` about a hover orbit, in the error coordinates of
:mod:`mfi.control.errors`) into a discrete :class:`control.StateSpace` with ``dt`` one wingbeat
of the orbit, named states and named inputs, so that python-control's own tools apply to it:
``control.poles``, ``control.dlqr``, ``control.place``, margins, simulations.  With
``integrators=True`` it carries the four integrators of the project's LQR
(:func:`mfi.control.lqr.lqr_problem`), and ``control.dlqr`` on it with the LQR's weights gives
the LQR's gain.

Example::

    from dataclasses import replace
    from mfi.model import default_model
    from mfi.sim.trim import find_trim, linearize
    m = replace(default_model(), kinematics="stroke")
    sys = wingbeat_statespace(linearize(m, find_trim(m)), "stroke")
    control.poles(sys)        # the open-loop wingbeat map: unstable in attitude

python-control is an optional dependency, imported when a state space is built.
"""

from __future__ import annotations

import numpy as np

from mfi.control.errors import ERROR_SIZE
from mfi.control.linearization import Linearization
from mfi.control.lqr import N_INT, LQRWeights, lqr_problem
from mfi.kinematics import family

__all__ = ["ERROR_STATES", "INTEGRATOR_STATES", "wingbeat_statespace"]

#: Names of the 12 error coordinates (:mod:`mfi.control.errors`): position and velocity in the
#: heading frame, the tilt rotation vector (x, y) and the yaw, the body rates.
ERROR_STATES = ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "tilt_x_rad", "tilt_y_rad",
                "yaw_rad", "p_radps", "q_radps", "r_radps")
#: Names of the LQR's integrators: horizontal position and altitude (heading frame), yaw.
INTEGRATOR_STATES = ("int_x_m", "int_y_m", "int_z_m", "int_yaw_rad")


def wingbeat_statespace(lin: Linearization, kinematics: str, integrators: bool = False):
    """The map about the orbit as a discrete :class:`control.StateSpace` (``dt`` = 1 / f*).

    Parameters
    ----------
    lin : Linearization
        :func:`mfi.sim.trim.linearize` of a model about its hover orbit.
    kinematics : str
        The family the linearisation was made for: it names the inputs (deviations of its four
        parameters from the orbit's, ``d<name>``).
    integrators : bool
        Append the LQR's four integrators (16 states); the outputs are then the 16 states.

    Returns
    -------
    control.StateSpace
        States :data:`ERROR_STATES` (+ :data:`INTEGRATOR_STATES`), inputs ``d<param>``, outputs
        the states (``C = I``, ``D = 0``), ``dt`` the orbit's wingbeat period [s].
    """
    import control  # lazy: optional dependency (mfi[analysis])

    if integrators:
        A, B, _, _, _ = lqr_problem(lin, LQRWeights(), kinematics)
        states = ERROR_STATES + INTEGRATOR_STATES
    else:
        A, B = np.asarray(lin.A, dtype=float), np.asarray(lin.B, dtype=float)
        states = ERROR_STATES
    n = ERROR_SIZE + (N_INT if integrators else 0)
    inputs = tuple(f"d{p}" for p in family(kinematics).params)
    dt_s = 1.0 / float(lin.trim.params[3])
    return control.ss(A, B, np.eye(n), np.zeros((n, B.shape[1])), dt=dt_s, states=list(states),
                      inputs=list(inputs), outputs=list(states), name=f"wingbeat_map_{kinematics}")
