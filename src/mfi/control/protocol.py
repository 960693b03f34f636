"""The controller protocol: what the flight loop (:func:`mfi.sim.simulate`) needs of a controller.

A controller is called once per wingbeat, at the wingbeat boundary, with the state it is shown
(the true state, or an estimator's output) and its own memory ``c``, and returns the wing
parameters of the next wingbeat with its next memory::

    c = ctl.init()
    params, c = ctl.update(x, c)      # params = (alpha_r, alpha_l, gamma, f), shape (4,)

``kinematics`` names the family of wing kinematics the parameters are meant for (``"paper"`` or
``"antisymmetric"``; ``None`` for a controller that flies any); the flight loop refuses a model
whose kinematics differ.  ``lo`` and ``hi`` are the parameter limits it respects.

A controller may also carry a :class:`CompiledLaw` as its ``law`` attribute: the same update as
a compiled function of flat arrays, registered in :mod:`mfi.control.laws`.  The flight loop then
runs the whole flight in compiled code (single flights and batches alike); without one it calls
``update`` from Python once per wingbeat, which is slower but otherwise the same.  A compiled
law's module declares it once as a :class:`Law` (its compiled function, name, summary and the
:class:`Layout` of its data); a controller that runs one takes its ``init`` and ``update`` from
:func:`compiled_methods`.

A custom controller is a class with these members; it need not inherit from anything::

    class Hold:
        name, kinematics = "hold", None
        lo, hi = np.r_[-1, -1, -1, 100.0], np.r_[1, 1, 1, 160.0]
        def init(self):
            return None
        def update(self, x, c):
            return np.array([0.0, 0.0, 0.0, 129.7]), c
"""

from __future__ import annotations

import importlib
from collections import namedtuple
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mfi.errors import MfiInputError
from mfi.registry import Registry

__all__ = ["Controller", "CompiledLaw", "Law", "Layout", "COMPILED_LAWS", "check_kinematics",
           "compiled_law", "compiled_methods", "LQRBox"]


class LQRBox:
    """The family and the parameter box of a controller built around an LQR (its ``lqr``
    attribute): the ``kinematics``, ``lo`` and ``hi`` members of :class:`Controller`, read
    from it, for the laws that switch to, wrap or track with one."""

    @property
    def kinematics(self) -> str:
        return self.lqr.kinematics

    @property
    def lo(self) -> np.ndarray:
        return self.lqr.lo

    @property
    def hi(self) -> np.ndarray:
        return self.lqr.hi


@runtime_checkable
class Controller(Protocol):
    """Members every controller has (see the module docstring)."""

    name: str
    kinematics: str | None
    lo: np.ndarray
    hi: np.ndarray

    def init(self) -> Any:
        """The controller's memory at the start of a flight."""
        ...

    def update(self, x: np.ndarray, c: Any) -> tuple[np.ndarray, Any]:
        """Parameters (4,) for the next wingbeat from state ``x`` (13,), and the next memory."""
        ...


class Layout:
    """The named fields of a compiled law's flat data array, in order.

    Each field is ``(name, size)``; the offsets follow from the sizes, so no offset is written
    by hand.  The last field may have size ``None``: the rest of the array (tables of any
    length).  :attr:`at` holds the offsets as a named tuple, which numba freezes into a compiled
    law as constants (``data[D.K + 1]`` with ``D = LAYOUT.at``); :meth:`pack` builds the data by
    name.

    Parameters
    ----------
    *fields : (str, int or None)
        Name and length of each field.

    Examples
    --------
    >>> L = Layout(("K", 2), ("F0", 1), ("TABLES", None))
    >>> L.at.F0, L.size
    (2, 3)
    >>> L.pack(K=[1.0, 2.0], F0=3.0, TABLES=[4.0, 5.0]).tolist()
    [1.0, 2.0, 3.0, 4.0, 5.0]
    """

    def __init__(self, *fields: tuple[str, int | None]):
        names = [n for n, _ in fields]
        sizes = [k for _, k in fields]
        if len(set(names)) != len(names) or None in sizes[:-1]:
            raise ValueError(f"a layout needs unique field names and sizes (only the last may "
                             f"be None): {fields}")
        offsets = np.cumsum([0] + [k or 0 for k in sizes[:-1]]).tolist()
        self.fields = tuple(fields)
        self.at = namedtuple("Offsets", names)(*offsets)
        #: length of the fixed fields (of the whole array when no field is open-ended)
        self.size = sum(k or 0 for k in sizes)

    def pack(self, **values) -> np.ndarray:
        """The data array (float64, contiguous) from one value per field, checked by size."""
        if set(values) != set(self.at._fields):
            raise ValueError(f"a layout of {list(self.at._fields)} got {sorted(values)}")
        parts = []
        for name, size in self.fields:
            v = np.asarray(values[name], dtype=float).ravel()
            if size is not None and v.size != size:
                raise ValueError(f"field {name} needs {size} values, got {v.size}")
            parts.append(v)
        return np.ascontiguousarray(np.concatenate(parts))

    def __repr__(self) -> str:
        return "Layout(" + ", ".join(f"{n} ({'rest' if k is None else k})"
                                     for n, k in self.fields) + ")"

    def __reduce__(self):
        # the offsets' named tuple class is made here, per layout: rebuild it, do not pickle it
        return Layout, self.fields


@dataclass(frozen=True, eq=False)
class Law:
    """A compiled controller law, as its module declares it (once).

    Attributes
    ----------
    name : str
        The law's name in :data:`COMPILED_LAWS`.
    function : numba dispatcher
        ``function(x, c, data, u, c_next)``: state ``x`` (13,), memory ``c`` (C,), data (D,);
        writes the parameters ``u`` (4,) and the next memory ``c_next`` (C,).
    summary : str
        One line for the docs.
    layout : Layout
        The fields of its data.
    """

    name: str
    function: Any
    summary: str
    layout: Layout

    @property
    def code(self) -> int:
        """The law's registry code: what the flight kernels dispatch on."""
        e = COMPILED_LAWS.get(self.name)
        if e is not self:
            raise MfiInputError(f"compiled law {self.name!r} is not registered: add one line "
                                f"for it to mfi/control/laws.py (its docstring shows it)")
        return COMPILED_LAWS.code(self.name)

    def __reduce__(self):
        # by reference: a controller sent to another process must carry the registered law
        return _declared_law, (getattr(self.function, "py_func", self.function).__module__,
                               self.name)


def _declared_law(module: str, name: str) -> Law:
    """The :class:`Law` called ``name`` that module ``module`` declares (unpickling a law)."""
    for value in vars(importlib.import_module(module)).values():
        if isinstance(value, Law) and value.name == name:
            return value
    raise ValueError(f"module {module} declares no compiled law {name!r}")


#: Every compiled law by name, with its code (the order of registration).  Filled in
#: :mod:`mfi.control.laws`, which builds the kernels' dispatch from it; it lives here, below the
#: laws, so that a :class:`CompiledLaw` can name its code.
COMPILED_LAWS: Registry[Law] = Registry("compiled law")


@dataclass(frozen=True)
class CompiledLaw:
    """A controller's update as a compiled function of flat arrays.

    Attributes
    ----------
    law : Law
        The compiled update (registered in :mod:`mfi.control.laws`).
    data : array, shape (D,)
        The law's constant data (gains, trim, limits), in the law's :class:`Layout`.
    c0 : array, shape (C,)
        The controller's memory at the start of a flight (``C`` may be 0).
    """

    law: Law
    data: np.ndarray
    c0: np.ndarray

    @property
    def kind(self) -> int:
        """Registry code of the compiled update (:data:`COMPILED_LAWS`)."""
        return self.law.code

    def init(self) -> np.ndarray:
        """The memory at the start of a flight (a copy of ``c0``)."""
        return self.c0.copy()

    def update(self, x: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One call of the compiled law from Python: parameters (4,) and the next memory."""
        u, c_next = np.empty(4), np.empty(self.c0.shape[0])
        self.law.function(np.asarray(x, dtype=float), np.asarray(c, dtype=float), self.data, u,
                          c_next)
        return u, c_next


def compiled_methods():
    """``init`` and ``update`` of a controller whose ``law`` attribute is a :class:`CompiledLaw`:
    the controller's class body says ``init, update = compiled_methods()``."""

    def init(self) -> np.ndarray:
        """The controller's memory at the start of a flight."""
        return self.law.init()

    def update(self, x: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameters (4,) for the next wingbeat from state ``x`` (13,), and the next memory."""
        return self.law.update(x, c)

    return init, update


def compiled_law(controller) -> CompiledLaw | None:
    """The controller's :class:`CompiledLaw`, or None if it has none."""
    law = getattr(controller, "law", None)
    return law if isinstance(law, CompiledLaw) else None


def check_kinematics(model, controller) -> None:
    """Raise :class:`MfiInputError` if ``controller`` flies other kinematics than ``model``."""
    for attr in ("init", "update"):
        if not callable(getattr(controller, attr, None)):
            raise MfiInputError(f"a controller needs init() and update(x, c) methods; "
                                f"{type(controller).__name__} has no {attr}()")
    k = getattr(controller, "kinematics", None)
    if k is not None and k != model.kinematics:
        name = getattr(controller, "name", type(controller).__name__)
        raise MfiInputError(
            f"controller {name!r} was built for the {k!r} kinematics but the model flies "
            f"{model.kinematics!r}; fly the model that build_controller returns, or "
            f"dataclasses.replace(model, kinematics={k!r})")
