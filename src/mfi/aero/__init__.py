"""Quasi-steady blade-element aerodynamics of the wing pair (docs/spec.md section 3).

:mod:`mfi.aero.kernels` holds the compiled kernel used by the simulator;
:mod:`mfi.aero.reference` an independent plain-numpy implementation of the same equations used to
test it.  :func:`wrench_terms` is the user-facing breakdown by wing and term.
"""

from mfi.aero.kernels import TERM_NAMES, WING_NAMES, wrench_terms

__all__ = ["TERM_NAMES", "WING_NAMES", "wrench_terms"]
