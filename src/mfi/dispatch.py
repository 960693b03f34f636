"""A compiled dispatch on a registry's codes: how a kernel calls a part by its code.

numba cannot cache a kernel that takes a function as an argument, nor call through a tuple of
functions, so a kernel that must run "part number ``code``" (a controller law, a kinematics
family) calls one compiled function that compares the code with each registered part in turn.
:func:`compiled_dispatch` builds that function from the registry, as a chain of small compiled
closures, one per entry; each closes over its code and its part, which numba freezes as
constants, so the chain compiles to the same comparisons a hand-written ``if``/``elif`` would
and is cached like any kernel.  A new entry in the registry is a new link; nothing is edited
by hand.
"""

from __future__ import annotations

from numba import njit

__all__ = ["compiled_dispatch"]


def _last(fallback):
    @njit(cache=True)
    def dispatch(code, *args):
        return fallback(*args)

    return dispatch


def _link(code, part, rest):
    @njit(cache=True)
    def dispatch(c, *args):
        if c == code:
            return part(*args)
        return rest(c, *args)

    return dispatch


def compiled_dispatch(parts, fallback):
    """A compiled ``dispatch(code, *args)`` that returns ``parts[code](*args)``.

    Parameters
    ----------
    parts : sequence of numba dispatchers
        The compiled parts in code order (:meth:`mfi.registry.Registry.values` of compiled
        entries); all take the same arguments and return the same type.
    fallback : numba dispatcher
        Called with the same arguments for a code that no part has (it typically writes NaN, so
        the flight ends as invalid).

    Returns
    -------
    numba dispatcher
        ``dispatch(code, *args)``.
    """
    d = _last(fallback)
    for code in range(len(parts) - 1, -1, -1):
        d = _link(code, parts[code], d)
    return d
