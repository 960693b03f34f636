"""Monte Carlo basin of attraction: many recoveries from random starts and model errors.

Flight ``i`` of a run draws everything random from its own generator,
``numpy.random.default_rng([seed, i])``: the initial position (each component uniform in
``[-max_position_mm, max_position_mm]``), attitude (roll, pitch, yaw each uniform in
``[-max_attitude_deg, max_attitude_deg]``), and, optionally, the mass and each principal inertia
scaled by ``1 + U(-e, e)`` with ``e`` the error in percent.  The controller is always designed on
the nominal model.  So a flight's result depends only on ``(seed, i)`` and the spec, never on
chunking, thread count or which machine ran it.

A run directory holds ``run.json`` (the spec, the hash of the preset's values and the code version),
``chunks/chunk-NNNNN.csv`` (each written atomically
when its flights finish) and, at the end, ``flights.csv``, ``basin.png`` and ``summary.json``.  An
interrupted run keeps its finished chunks; ``resume=True`` runs only the missing ones.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from mfi.body import hover_state
from mfi.errors import MfiInputError
from mfi.io import ensure_dir, write_csv_atomic, write_json_atomic
from mfi.model import default_model

__all__ = ["MonteCarloSpec", "draw_flight", "run_chunk", "run_montecarlo", "COLUMNS"]

COLUMNS = ("flight", "x0_mm", "y0_mm", "z0_mm", "roll0_deg", "pitch0_deg", "yaw0_deg",
           "mass_scale", "ixx_scale", "iyy_scale", "izz_scale", "recovered",
           "recovered_at_wingbeat", "final_position_error_mm", "final_attitude_error_deg",
           "status")


@dataclass(frozen=True)
class MonteCarloSpec:
    """Everything a Monte Carlo run depends on (stored as ``run.json``)."""

    n: int
    seed: int
    max_position_mm: float = 40.0
    max_attitude_deg: float = 60.0
    mass_error_pct: float = 0.0
    inertia_error_pct: float = 0.0
    wingbeats: int = 200
    controller: str = "lqr"
    preset: str = "mfi"
    chunk: int = 250

    def __post_init__(self) -> None:
        if self.n < 1 or self.chunk < 1 or self.wingbeats < 1:
            raise MfiInputError("--n, --chunk and --wingbeats must be at least 1")
        for name in ("max_position_mm", "max_attitude_deg", "mass_error_pct",
                     "inertia_error_pct"):
            v = getattr(self, name)
            if not (v >= 0 and np.isfinite(v)):
                raise MfiInputError(f"--{name.replace('_', '-')} must be a finite number >= 0")
        if self.mass_error_pct >= 100 or self.inertia_error_pct >= 100:
            raise MfiInputError("model errors must stay below 100 %")

    @property
    def n_chunks(self) -> int:
        return -(-self.n // self.chunk)

    def chunk_range(self, c: int) -> range:
        return range(c * self.chunk, min(self.n, (c + 1) * self.chunk))


def draw_flight(spec: MonteCarloSpec, i: int) -> tuple[np.ndarray, float, np.ndarray]:
    """Initial state (13,), mass scale and inertia scales (3,) of flight ``i``."""
    rng = np.random.default_rng([spec.seed, i])
    pos = rng.uniform(-1, 1, 3) * spec.max_position_mm * 1e-3
    att = np.radians(rng.uniform(-1, 1, 3) * spec.max_attitude_deg)
    mass = 1.0 + rng.uniform(-1, 1) * spec.mass_error_pct / 100
    inertia = 1.0 + rng.uniform(-1, 1, 3) * spec.inertia_error_pct / 100
    return hover_state(pos, att), float(mass), inertia


def _setup(controller: str, preset: str):
    """Nominal model and controller, built once per process and preset contents."""
    return _build(controller, default_model(preset))


@lru_cache(maxsize=4)
def _build(controller: str, model):
    # keyed by the model's values (frozen dataclass), so an edited preset file is never stale
    from mfi.control.registry import build_controller

    ctl, fly_model, _ = build_controller(controller, model)
    return ctl, fly_model


def run_chunk(spec_json: str, c: int) -> list[list]:
    """Fly the flights of chunk ``c``; returns their CSV rows (see ``COLUMNS``).

    Takes the spec as JSON so that it can be shipped to a Dask worker as is.
    """
    from mfi.batch import perturbed_packed, simulate_batch_lqr
    from mfi.body import euler_from_quat
    from mfi.control.lqr import LQRController
    from mfi.experiments.hover import recovery_table
    from mfi.sim import simulate

    spec = MonteCarloSpec(**json.loads(spec_json))
    ctl, model = _setup(spec.controller, spec.preset)
    idx = list(spec.chunk_range(c))
    draws = [draw_flight(spec, i) for i in idx]
    X0 = np.array([d[0] for d in draws])
    P = perturbed_packed(model, np.array([d[1] for d in draws]), np.array([d[2] for d in draws]))
    if isinstance(ctl, LQRController):
        res = simulate_batch_lqr(model, ctl, X0, spec.wingbeats, packed=P)
        states, status = res.states, res.status
    else:  # controllers without a compiled law fly one by one
        recs = [simulate(model, x0, controller=ctl, n_wingbeats=spec.wingbeats, packed=p)
                for x0, p in zip(X0, P, strict=True)]
        states = np.array([np.concatenate([r.states, np.repeat(r.states[-1:], spec.wingbeats
                                                               + 1 - len(r.states), 0)])
                           for r in recs])
        status = [r.status for r in recs]
    tab = recovery_table(states, np.array([s == "ok" for s in status]))
    att0 = np.degrees(euler_from_quat(X0[:, 6:10]))
    rows = []
    for j, i in enumerate(idx):
        k = int(tab["recovered_at"][j])
        rows.append([i, *(X0[j, :3] * 1e3).tolist(), *att0[j].tolist(), draws[j][1],
                     *draws[j][2].tolist(), int(k >= 0), "" if k < 0 else k,
                     float(tab["final_position_mm"][j]), float(tab["final_attitude_deg"][j]),
                     status[j]])
    return rows


def _chunk_path(out: Path, c: int) -> Path:
    return out / "chunks" / f"chunk-{c:05d}.csv"


def _read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _prepare(spec: MonteCarloSpec, out: Path, resume: bool) -> list[int]:
    """Write or check ``run.json``; return the chunks still to run."""
    from mfi.cache import code_version

    # the preset's values and the code, not just its name or path: an edited preset file or a
    # changed kernel must not be mixed into a resumed run
    mine = asdict(spec) | {"model_key": default_model(spec.preset).key(), "code": code_version()}
    ensure_dir(out / "chunks")
    manifest = out / "run.json"
    if manifest.is_file():
        theirs = json.loads(manifest.read_text())
        if not resume:
            raise MfiInputError(f"{out} already holds a Monte Carlo run; pass --resume to "
                                "continue it or choose another --out")
        if theirs != mine:
            diff = sorted(k for k in mine if theirs.get(k) != mine[k])
            raise MfiInputError(f"cannot resume {out}: the run there differs in {diff}; use "
                                "the same options or another --out")
    else:
        write_json_atomic(manifest, mine)
    return [c for c in range(spec.n_chunks) if not _chunk_path(out, c).is_file()]


Progress = Callable[[int, int], None]


def run_montecarlo(spec: MonteCarloSpec, out_dir: str | Path, resume: bool = False,
                   scheduler: str | None = None, progress: Progress | None = None) -> dict:
    """Run (or resume) a Monte Carlo study into ``out_dir``; returns the summary dict.

    Parameters
    ----------
    scheduler : str, optional
        Address of a Dask distributed scheduler; chunks are sent to its workers (which need
        ``mfi`` installed).  Without it the chunks run here on all cores.
    progress : callable, optional
        ``progress(flights_done, n)``.
    """
    out = Path(out_dir)
    todo = _prepare(spec, out, resume)
    spec_json = json.dumps(asdict(spec))
    done = sum(len(spec.chunk_range(c)) for c in range(spec.n_chunks) if c not in todo)

    def store(c: int, rows: list[list]) -> None:
        nonlocal done
        write_csv_atomic(_chunk_path(out, c), COLUMNS, rows)
        done += len(rows)
        if progress:
            progress(done, spec.n)

    if progress:
        progress(done, spec.n)
    if scheduler:
        _run_dask(scheduler, spec_json, todo, store)
    else:
        for c in todo:
            store(c, run_chunk(spec_json, c))
    return _finish(spec, out)


def _run_dask(address: str, spec_json: str, todo: list[int], store) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise MfiInputError("--scheduler needs dask distributed: pip install 'mfi[dask]'") \
            from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as e:
        raise MfiInputError(f"cannot reach the Dask scheduler at {address!r} ({e})") from None
    try:
        futures = {client.submit(run_chunk, spec_json, c, pure=False): c for c in todo}
        for fut in as_completed(futures):
            store(futures[fut], fut.result())
    finally:
        client.close()


def _finish(spec: MonteCarloSpec, out: Path) -> dict:
    rows = []
    for c in range(spec.n_chunks):
        rows += _read_rows(_chunk_path(out, c))
    rows.sort(key=lambda r: int(r["flight"]))
    write_csv_atomic(out / "flights.csv", COLUMNS, [[r[k] for k in COLUMNS] for r in rows])
    rec = np.array([r["recovered"] == "1" for r in rows])
    wb = np.array([float(r["recovered_at_wingbeat"]) for r in rows if r["recovered"] == "1"])
    failures = [{"flight": int(r["flight"]),
                 "position_mm": [float(r[k]) for k in ("x0_mm", "y0_mm", "z0_mm")],
                 "attitude_deg": [float(r[k]) for k in ("roll0_deg", "pitch0_deg", "yaw0_deg")],
                 "status": r["status"]} for r in rows if r["recovered"] != "1"]
    summary = {"n": spec.n, "seed": spec.seed, "success_rate": float(rec.mean()),
               "median_recovery_wingbeats": float(np.median(wb)) if len(wb) else None,
               "failures": failures[:1000], "failures_total": len(failures),
               "spec": asdict(spec), "table": str(out / "flights.csv")}
    from mfi import plotting

    summary["figure"] = str(plotting.save(plotting.basin_figure(rows, spec), out / "basin.png"))
    write_json_atomic(out / "summary.json", summary)
    return summary
