"""A compiled dispatch on a registry's codes: how a kernel calls a part by its code.

numba cannot cache a kernel that takes a function as an argument, nor call through a tuple of
functions, so a kernel that must run "part number ``code``" (a controller law, a kinematics
family) calls one compiled function that compares the code with each registered part in turn.
:func:`compiled_dispatch` builds that function from the registry, as a chain of small compiled
functions, one per entry; each holds its code and its part as constants, and numba inlines the
links into the kernel that calls the chain, so the chain compiles to the comparisons a
hand-written ``if``/``elif`` would (a chain of calls instead costs some 25 ns a link at every
force evaluation, about 10 % of a flight).  A new entry in the registry is a new link; nothing
is edited by hand.

The links are compiled where a kernel is, and cached with it; they are not cached on their own
(numba's cache key of a function built at run time holds its parts' per-process identities,
so such an entry would never be found again).  Each link has its own name,
``<name>_<code>``: numba names compiled functions after their Python names, and two links of
one name could be confused by the linker when one kernel is loaded from the cache and another
link compiled in the same process.
"""

from __future__ import annotations

from mfi.jit import njit

__all__ = ["compiled_dispatch"]

# a link written out for a fixed number of arguments, which numba inlines (it inlines no
# function with *args): ``c`` is the code the caller asks for
_LINK = """
def {fn}(c, {args}):
    if c == code:
        return part({args})
    return rest(c, {args})
"""
_LAST = """
def {fn}(c, {args}):
    return fallback({args})
"""


def _compiled(template: str, fn: str, arity: int, constants: dict):
    """The function of ``template`` named ``fn`` with ``arity`` arguments, compiled inlined;
    ``constants`` are its globals (numba freezes them)."""
    args = ", ".join(f"a{i}" for i in range(arity))
    space = dict(constants)
    exec(compile(template.format(fn=fn, args=args), f"<mfi.dispatch {fn}>", "exec"), space)
    return njit(inline="always")(space[fn])


def compiled_dispatch(parts, fallback, *, name: str, arity: int, codes=None):
    """A compiled ``dispatch(code, a0, ..., a{arity-1})`` that returns ``parts[i](a0, ...)`` for
    ``code == codes[i]``, and ``fallback(a0, ...)`` for any other code.

    Parameters
    ----------
    parts : sequence of numba dispatchers
        The compiled parts (:meth:`mfi.registry.Registry.values` of compiled entries), all with
        the same arguments and the same return type.
    fallback : numba dispatcher
        Called for a code that no part has (it typically writes NaN, so the flight ends as
        invalid).
    name : str
        Prefix of the links' names, unique to this chain (``"law"``, ``"wing6"``).
    arity : int
        Number of arguments of the parts.
    codes : sequence of int, optional
        The code of each part (default: its position, the registry's code).

    Returns
    -------
    numba dispatcher
        ``dispatch(code, *args)``, compiled into (and cached with) the kernel that calls it.
    """
    codes = range(len(parts)) if codes is None else list(codes)
    if len(codes) != len(parts) or len(set(codes)) != len(codes):
        raise ValueError(f"dispatch {name!r}: one distinct code per part, got {list(codes)}")
    d = _compiled(_LAST, f"{name}_fallback", arity, {"fallback": fallback})
    for code, part in reversed(list(zip(codes, parts, strict=True))):
        d = _compiled(_LINK, f"{name}_{code}", arity, {"code": code, "part": part, "rest": d})
    return d
