"""The one registry mechanism and the compiled dispatch on its codes."""

import numpy as np
import pytest
from numba import njit

from mfi.dispatch import compiled_dispatch
from mfi.errors import MfiInputError
from mfi.registry import Registry


def test_codes_follow_the_order_of_registration_and_names_are_unique():
    r = Registry("widget", option="--widget")
    r.add("a", 1, "the first")
    r.add("b", 2)
    assert [e.code for e in r.entries()] == [0, 1]
    assert r.code("b") == 1 and r.by_code(0).name == "a" and r["a"] == 1
    with pytest.raises(ValueError, match="registered twice"):
        r.add("a", 3)
    with pytest.raises(MfiInputError,
                       match=r"unknown widget 'c' for --widget; use one of \['a', 'b'\]"):
        r["c"]
    assert r.help(default="a") == "a (the default): the first; b."
    assert r.table().splitlines()[2] == "| `a` | the first |"


@njit(cache=True)
def _plus(x, u):
    u[0] = x + 1.0
    return 1


@njit(cache=True)
def _times(x, u):
    u[0] = x * 2.0
    return 2


@njit(cache=True)
def _none(x, u):
    u[0] = np.nan
    return -1


def test_the_compiled_dispatch_calls_the_part_with_the_code():
    d = compiled_dispatch((_plus, _times), _none, name="test", arity=2)
    u = np.zeros(1)
    assert d(0, 3.0, u) == 1 and u[0] == 4.0
    assert d(1, 3.0, u) == 2 and u[0] == 6.0
    assert d(7, 3.0, u) == -1 and np.isnan(u[0])
