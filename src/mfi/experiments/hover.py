"""Paper Fig. 7: recovery to hover from a displaced, tilted and turned start, under a controller.

``recovered at wingbeat k``: from row ``k`` to the last row every wingbeat-boundary state has
``|p| <= 2 mm`` and ``max(|roll|, |pitch|, |yaw|) <= 3 deg``.  Chatter is the largest such error
over the last 50 rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mfi.body import euler_from_quat, hover_state
from mfi.io import ensure_dir, write_csv_atomic
from mfi.sim import FlightRecord, simulate

__all__ = ["PAPER_POSITION_MM", "PAPER_ATTITUDE_DEG", "RECOVERY_POSITION_MM",
           "RECOVERY_ATTITUDE_DEG", "HoverResult", "recovery_metrics", "run_hover",
           "write_hover", "CSV_COLUMNS"]

PAPER_POSITION_MM = (15.0, 40.0, -20.0)
PAPER_ATTITUDE_DEG = (30.0, -45.0, 60.0)
RECOVERY_POSITION_MM = 2.0
RECOVERY_ATTITUDE_DEG = 3.0
CHATTER_ROWS = 50
CSV_COLUMNS = ("wingbeat", "t_s", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "qw", "qx",
               "qy", "qz", "wx_radps", "wy_radps", "wz_radps", "roll_rad", "pitch_rad",
               "yaw_rad", "alpha_r", "alpha_l", "gamma", "f_hz")


@dataclass(frozen=True)
class RecoveryMetrics:
    """Recovery figures of a flight (see module docstring); distances in mm, angles in deg."""

    recovered_at_wingbeat: int | None
    recovered_at_s: float | None
    final_position_error_mm: float
    final_attitude_error_deg: float
    chatter_position_mm: float
    chatter_attitude_deg: float
    saturated_fraction: float  # share of wingbeats with some parameter at its limit


def recovery_metrics(rec: FlightRecord, lo: np.ndarray | None = None,
                     hi: np.ndarray | None = None) -> RecoveryMetrics:
    """Recovery figures of a flight record; a flight that stopped early never recovers."""
    pos = np.linalg.norm(rec.states[:, 0:3], axis=1) * 1e3
    att = np.degrees(np.abs(euler_from_quat(rec.states[:, 6:10])).max(axis=1))
    ok = (pos <= RECOVERY_POSITION_MM) & (att <= RECOVERY_ATTITUDE_DEG)
    k = None
    if rec.status == "ok" and ok[-1]:
        bad = np.flatnonzero(~ok)
        k = int(bad[-1] + 1) if len(bad) else 0
    tail = slice(max(0, len(pos) - CHATTER_ROWS), None)
    sat = 0.0
    if lo is not None and rec.wingbeats:
        at_limit = (rec.params <= lo + 1e-12) | (rec.params >= hi - 1e-12)
        sat = float(at_limit.any(axis=1).mean())
    return RecoveryMetrics(
        recovered_at_wingbeat=k, recovered_at_s=None if k is None else float(rec.t_s[k]),
        final_position_error_mm=float(pos[-1]), final_attitude_error_deg=float(att[-1]),
        chatter_position_mm=float(pos[tail].max()), chatter_attitude_deg=float(att[tail].max()),
        saturated_fraction=sat)


@dataclass(frozen=True)
class HoverResult:
    """A hover flight with its controller and metrics."""

    controller: str
    roll_parameterization: str
    f0_hz: float
    record: FlightRecord
    metrics: RecoveryMetrics


def run_hover(controller, model, wingbeats: int = 200, position_mm=PAPER_POSITION_MM,
              attitude_deg=PAPER_ATTITUDE_DEG, f0_hz: float = float("nan")) -> HoverResult:
    """Fly ``wingbeats`` wingbeats from rest at the given displacement and ZYX attitude."""
    x0 = hover_state(np.asarray(position_mm, dtype=float) * 1e-3,
                     np.radians(np.asarray(attitude_deg, dtype=float)))
    rec = simulate(model, x0, controller=controller, n_wingbeats=wingbeats)
    met = recovery_metrics(rec, getattr(controller, "lo", None), getattr(controller, "hi", None))
    return HoverResult(controller=controller.name,
                       roll_parameterization=model.roll_parameterization, f0_hz=f0_hz,
                       record=rec, metrics=met)


def write_hover(res: HoverResult, out_dir: str | Path, figure: bool = True) -> dict[str, str]:
    """Write ``hover.csv`` (one row per wingbeat boundary) and ``hover.png`` (Fig. 7)."""
    d = ensure_dir(out_dir)
    rec = res.record
    eul = euler_from_quat(rec.states[:, 6:10])
    rows = []
    for k in range(len(rec.states)):
        par = list(map(float, rec.params[k])) if k < rec.wingbeats else [None] * 4
        rows.append([k, float(rec.t_s[k]), *map(float, rec.states[k]), *map(float, eul[k]),
                     *par])
    files = {"csv": str(write_csv_atomic(d / "hover.csv", CSV_COLUMNS, rows))}
    if figure:
        from mfi import plotting

        files["figure"] = str(plotting.save(plotting.hover_figure(res), d / "hover.png"))
    return files
