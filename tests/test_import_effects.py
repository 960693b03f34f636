"""No side effects at import or in a batch (issue 21): importing the package, the preset parser or
the CLI sets no environment variable and hashes nothing; the first kernel module configures
numba's cache; the figure modules leave the matplotlib backend alone; ``simulate_batch`` leaves
numba's thread count as it found it."""

import ast
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest

import mfi
from mfi.body import hover_state
from mfi.controllers import build_controller
from mfi.kernel_reach import JIT_DECORATORS
from mfi.model import Numerics
from mfi.sim import flight, simulate_batch

_LIGHT_IMPORTS = """
import json, os, sys
before = dict(os.environ)
import mfi.codehash as codehash
calls = []
def counting(f):
    def g(*a, **k):
        calls.append(f.__name__)
        return f(*a, **k)
    return g
codehash.source_hash = counting(codehash.source_hash)
codehash.kernel_hash = counting(codehash.kernel_hash)
codehash.reachable_sources = counting(codehash.reachable_sources)
import mfi, mfi.morphology, mfi.cli
light = {"env_unchanged": dict(os.environ) == before, "hashed": list(calls),
         "configured": codehash._configured is not None, "numba": "numba" in sys.modules}
import mfi.jit
print(json.dumps({"light": light, "hashed_by_jit": calls,
                  "cache": os.environ.get("NUMBA_CACHE_DIR"),
                  "dir": str(codehash.numba_cache_dir())}))
"""


def _python(code: str, env: dict | None = None) -> str:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True, env={**os.environ, **(env or {})})
    return out.stdout


def test_importing_the_package_parser_or_cli_sets_nothing_and_hashes_nothing(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["MFI_NUMBA_CACHE_DIR"] = str(tmp_path / "nb")
    out = subprocess.run([sys.executable, "-c", _LIGHT_IMPORTS], capture_output=True,
                         text=True, timeout=120, check=True, env=env)
    got = json.loads(out.stdout)
    assert got["light"] == {"env_unchanged": True, "hashed": [], "configured": False,
                            "numba": False}, got
    # the decorator module is where the cache gets configured, once, with one kernel hash
    assert got["hashed_by_jit"] == ["kernel_hash", "reachable_sources"]
    assert got["cache"] == got["dir"] and got["dir"].startswith(str(tmp_path / "nb"))


_HELP = """
import contextlib, io, json, os, sys
os.environ.pop("NUMBA_CACHE_DIR", None)
import mfi.codehash as codehash
calls = []
real = codehash.kernel_hash
codehash.kernel_hash = lambda *a: calls.append(1) or real(*a)
import mfi.cli
for args in (["--help"], ["hover", "--help"], ["--version"]):
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        mfi.cli.main(args)
print(json.dumps({"hashed": len(calls), "numba": "numba" in sys.modules,
                  "env": "NUMBA_CACHE_DIR" in os.environ}))
"""


def test_help_and_version_hash_nothing():
    got = json.loads(_python(_HELP).splitlines()[-1])
    assert got == {"hashed": 0, "numba": False, "env": False}


_BACKEND = """
import matplotlib
matplotlib.use("{backend}")
import mfi.plotting, mfi.animation
import matplotlib.pyplot as plt
fig, _ = mfi.plotting._subplots(1, 2, figsize=(3, 2))
mfi.plotting.save(fig, "{png}")
print(matplotlib.get_backend(), len(plt.get_fignums()))
"""


@pytest.mark.parametrize("backend", ["svg", "pdf"])
def test_the_figure_modules_leave_the_backend_alone(tmp_path, backend):
    png = tmp_path / "f.png"
    out = _python(_BACKEND.format(backend=backend, png=png))
    assert out.split() == [backend, "0"]  # and no pyplot figure was opened
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def batch_setup(model):
    ctl, m = build_controller("lqr", model)[:2]
    m = replace(m, numerics=Numerics(steps_per_wingbeat=8, span_stations=2))
    X0 = np.stack([hover_state((0.01, 0.0, 0.0), (0.1, 0.0, 0.0))] * 3)
    return m, X0, ctl


def _threads_seen(monkeypatch, raise_inside=False):
    seen = []

    def counting(real):
        def part(*args):
            seen.append(numba.get_num_threads())
            if raise_inside:
                raise KeyboardInterrupt
            return real(*args)
        return part

    for name in ("batch_part", "lanes_part"):  # the scalar and the lane batch kernel
        monkeypatch.setattr(flight, name, counting(getattr(flight, name)))
    return seen


def test_simulate_batch_leaves_numba_threads_as_it_found_them(batch_setup, monkeypatch):
    m, X0, ctl = batch_setup
    most = numba.config.NUMBA_NUM_THREADS
    old = numba.get_num_threads()
    try:
        for start, parallel in ((most, False), (1, True), (most, True)):
            numba.set_num_threads(start)
            seen = _threads_seen(monkeypatch)
            simulate_batch(m, X0, controller=ctl, n_wingbeats=3, parallel=parallel)
            assert seen and set(seen) == {start if parallel else 1}
            assert numba.get_num_threads() == start
        numba.set_num_threads(most)
        seen = _threads_seen(monkeypatch, raise_inside=True)
        with pytest.raises(KeyboardInterrupt):
            simulate_batch(m, X0, controller=ctl, n_wingbeats=3, parallel=False)
        assert seen == [1] and numba.get_num_threads() == most  # restored on the way out
    finally:
        numba.set_num_threads(old)


def test_every_kernel_takes_its_decorator_from_mfi_jit():
    """A module that decorated with numba's own ``njit`` could be imported before the cache is
    configured and cache its kernels elsewhere: only :mod:`mfi.jit` imports them from numba."""
    wrong = []
    for path in sorted(Path(mfi.__file__).parent.rglob("*.py")):
        if path.name == "jit.py" and path.parent.name == "mfi":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = set()
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("numba"):
                names = {a.name for a in node.names} & (JIT_DECORATORS | {"prange"})
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                names = {node.attr} & JIT_DECORATORS if node.value.id in ("numba", "nb") else set()
            wrong += [f"{path.name}:{node.lineno} {n}" for n in sorted(names)]
    assert wrong == []


def test_flying_a_hover_does_not_import_scipy_signal():
    """Start-up (issue 20 item 4): the flight path and the LQR import ``scipy.signal`` (about
    1.3 s) only where a pole placement needs it."""
    code = ("import sys; import mfi.cli.common, mfi.sim, mfi.controllers, mfi.control.lqr, "
            "mfi.experiments.hover; print('scipy.signal' in sys.modules)")
    assert _python(code).strip() == "False"
