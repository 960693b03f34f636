"""The outputs of a finished Monte Carlo run: the table of all flights, the figure, the summary.

The table is ``flights.csv`` (:data:`mfi.schema.MONTECARLO_COLUMNS`) or, with ``fmt="netcdf"``,
``montecarlo.nc`` (a Dataset over ``flight``: :func:`mfi.dataset.montecarlo_dataset`, the same
columns with their units from :data:`mfi.schema.MONTECARLO_SCHEMA`); the table of the other
format, left by an earlier ``--format``, is removed once the new one is written.  Then
``basin.png`` (:func:`mfi.plotting.basin_figure`) and ``summary.json``.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from mfi.dataset import montecarlo_dataset, write_netcdf_atomic
from mfi.experiments.montecarlo_spec import MonteCarloSpec
from mfi.io import remove_stale, write_csv_atomic, write_json_atomic
from mfi.schema import (
    MC_FLIGHT,
    MC_RECOVERED,
    MC_RECOVERED_AT,
    MC_START_ATTITUDE,
    MC_START_POSITION,
    MC_STATUS,
    MONTECARLO_COLUMNS,
    names,
)
from mfi.sensing.metrics import recovery_criterion
from mfi.sensing.suites import get_suite

__all__ = ["sensing_summary", "write_outputs"]

#: The most failures ``summary.json`` lists one by one (``failures_total`` counts them all).
FAILURES_LISTED = 1000


def sensing_summary(spec: MonteCarloSpec) -> dict:
    """Suite, estimator and the recovery criterion the run's ``recovered`` column means."""
    sensors = get_suite(spec.sensors).sensors if spec.sensed else None
    return {"suite": spec.sensors, "estimator": spec.estimator,
            "recovery_criterion": recovery_criterion(sensors)}


def _summary(spec: MonteCarloSpec, rows: list[dict], flown: str) -> dict:
    """``summary.json`` without the paths of the table and the figure."""
    recovered = [r[MC_RECOVERED.name] == "1" for r in rows]
    rec = np.array(recovered)
    wb = np.array([float(r[MC_RECOVERED_AT.name]) for r, ok in zip(rows, recovered, strict=True)
                   if ok])
    failures = [{"flight": int(r[MC_FLIGHT.name]),
                 "position_mm": [float(r[k]) for k in names(MC_START_POSITION)],
                 "attitude_deg": [float(r[k]) for k in names(MC_START_ATTITUDE)],
                 "status": r[MC_STATUS.name]}
                for r, ok in zip(rows, recovered, strict=True) if not ok]
    return {"n": spec.n, "seed": spec.seed, "success_rate": float(rec.mean()),
            "median_recovery_wingbeats": float(np.median(wb)) if len(wb) else None,
            "failures": failures[:FAILURES_LISTED], "failures_total": len(failures),
            "kinematics": flown, "spec": asdict(spec) | {"kinematics": flown},
            "sensing": sensing_summary(spec)}


def write_outputs(spec: MonteCarloSpec, out: Path, fmt: str, rows: list[dict],
                  flown: str) -> dict:
    """Write the table of all flights ``rows`` (dicts of the CSV cells, in flight order),
    ``basin.png`` and ``summary.json`` into ``out``; returns the summary.

    ``flown`` is the kinematics family the flights flew (the controller's default where the
    spec names none).
    """
    if fmt != "netcdf":
        table = write_csv_atomic(out / "flights.csv", MONTECARLO_COLUMNS,
                                 [[r[k] for k in MONTECARLO_COLUMNS] for r in rows])
        remove_stale(out, "montecarlo.nc")
    summary = _summary(spec, rows, flown)
    if fmt == "netcdf":
        attrs = {k: summary[k] for k in ("n", "seed", "success_rate",
                                          "median_recovery_wingbeats")}
        attrs |= {f"spec_{k}": v for k, v in summary["spec"].items()}
        table = write_netcdf_atomic(montecarlo_dataset(rows, attrs), out / "montecarlo.nc")
        remove_stale(out, "flights.csv")
    summary["table"] = str(table)
    from mfi import plotting  # lazy: start-up time (matplotlib, for the figure only)

    summary["figure"] = str(plotting.save(plotting.basin_figure(rows, spec), out / "basin.png"))
    write_json_atomic(out / "summary.json", summary)
    return summary
