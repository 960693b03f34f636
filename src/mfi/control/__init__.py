"""Hover control: trim orbit and linearisation, the paper's decoupled design and a full-state LQR.

:mod:`mfi.control.trim` finds the periodic hover orbit and linearises the wingbeat map about it;
:mod:`mfi.control.linear` holds the paper's SISO models, their discretisation and pole placement;
:mod:`mfi.control.paper` and :mod:`mfi.control.lqr` are the controllers;
:mod:`mfi.control.registry` builds a controller by name.
"""
