"""``mfi basin``: success rate against the angle from upright, for each controller.

For each controller (and the LQR also on the ``antisymmetric`` family) two Monte Carlo runs
(:mod:`mfi.experiments.montecarlo`) with uniformly random attitudes (uniform on SO(3)): starts
at rest, and moving and spinning starts (each velocity component in ``+-max_speed_mps``, each
body rate in ``+-max_rate_radps``).  The flights are binned by their angle from upright, the
angle between the body's z axis and the world's, ``theta = arccos(cos(roll) cos(pitch))`` for
ZYX Euler angles (the (3, 3) entry of ``R_WB``).  For uniform attitudes the body's z axis is
uniform on the sphere, so this angle has the density ``sin(theta) / 2``: few starts lie near
upright or upside down, most near 90 deg.  Each run lives in its own folder under the output
directory, so an interrupted or repeated study reuses the finished parts.  The output directory
is marked as the basin study's (:func:`mfi.io.claim_output`): a folder holding another
command's output, a Monte Carlo run's say, is refused.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mfi.errors import MfiInputError
from mfi.io import claim_output, write_json_atomic, write_text_atomic

__all__ = ["BasinConfig", "tilt_deg", "binned_success", "run_basin", "basin_table",
           "basin_figure", "default_runs", "BIN_EDGES_DEG", "SKIPPED"]

#: Bins of the angle from upright [deg].
BIN_EDGES_DEG = np.arange(0.0, 180.0 + 1e-9, 30.0)
#: Controllers left out by default: they recover none of the +-60 deg Euler box (docs/results.md).
SKIPPED = ("paper", "paper-monotone")


@dataclass(frozen=True)
class BasinConfig:
    """What ``mfi basin`` runs: flights per run, seed, the moving starts' ranges."""

    n: int = 250
    seed: int = 11
    max_position_mm: float = 40.0
    max_speed_mps: float = 0.3
    max_rate_radps: float = 20.0
    wingbeats: int = 200
    preset: str = "mfi"

    def __post_init__(self) -> None:
        if self.n < 1 or self.wingbeats < 1:
            raise MfiInputError(f"--n and --wingbeats must be at least 1, got {self.n} and "
                                f"{self.wingbeats}")


def default_runs() -> list[tuple[str, str | None, str]]:
    """``(controller, kinematics, label)``: the recovery studies' rows
    (:data:`mfi.controllers.STUDY_RUNS`: every controller that returns to the target, and the
    LQR also on the ``antisymmetric`` family) but the controllers of :data:`SKIPPED`."""
    from mfi.controllers import STUDY_RUNS  # lazy: start-up time

    return [run for run in STUDY_RUNS if run[0] not in SKIPPED]


def tilt_deg(roll_deg, pitch_deg) -> np.ndarray:
    """Angle from upright [deg] of ZYX attitudes: ``arccos(cos(roll) cos(pitch))``."""
    c = np.cos(np.radians(roll_deg)) * np.cos(np.radians(pitch_deg))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def binned_success(tilt: np.ndarray, recovered: np.ndarray, edges=BIN_EDGES_DEG
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Success rate and number of flights per bin of the angle from upright (NaN if empty)."""
    idx = np.clip(np.digitize(tilt, edges) - 1, 0, len(edges) - 2)
    count = np.bincount(idx, minlength=len(edges) - 1)
    good = np.bincount(idx, weights=recovered.astype(float), minlength=len(edges) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(count > 0, good / np.maximum(count, 1), np.nan)
    return rate, count


def _spec(cfg: BasinConfig, controller: str, kinematics: str | None, moving: bool):
    from mfi.experiments.montecarlo import MonteCarloSpec  # lazy: start-up time

    return MonteCarloSpec(n=cfg.n, seed=cfg.seed, max_position_mm=cfg.max_position_mm,
                          wingbeats=cfg.wingbeats, controller=controller, preset=cfg.preset,
                          kinematics=kinematics, attitude_sampling="uniform",
                          max_speed_mps=cfg.max_speed_mps if moving else 0.0,
                          max_rate_radps=cfg.max_rate_radps if moving else 0.0)


def _read(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:

    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    tilt = tilt_deg(np.array([float(r["roll0_deg"]) for r in rows]),
                    np.array([float(r["pitch0_deg"]) for r in rows]))
    ok = np.array([r["recovered"] == "1" for r in rows])
    wb = np.array([float(r["recovered_at_wingbeat"]) if r["recovered"] == "1" else np.nan
                   for r in rows])
    return tilt, ok, wb


def run_basin(cfg: BasinConfig, out_dir: str | Path, runs=None, progress=None) -> dict:
    """Run (or reuse) the Monte Carlo runs and write ``basin.png``, ``table.md``, ``basin.json``.

    ``runs``: ``(controller, kinematics, label)`` triples (default :func:`default_runs`).
    """
    from mfi.experiments.montecarlo import run_montecarlo  # lazy: start-up time

    out = Path(out_dir)
    claim_output(out, "basin")  # refuses a folder of another command (a montecarlo's basin.png)
    runs = default_runs() if runs is None else runs
    result = {"config": cfg.__dict__, "edges_deg": BIN_EDGES_DEG.tolist(), "runs": []}
    for controller, kin, label in runs:
        for moving in (False, True):
            where = out / label / ("moving" if moving else "rest")
            spec = _spec(cfg, controller, kin, moving)
            if progress:
                progress(f"{label}, {'moving and spinning' if moving else 'at rest'}")
            summ = run_montecarlo(spec, where, resume=(where / "run.json").is_file())
            tilt, ok, wb = _read(Path(summ["table"]))
            rate, count = binned_success(tilt, ok)
            result["runs"].append({
                "label": label, "controller": controller, "kinematics": kin, "moving": moving,
                "success_rate": float(ok.mean()), "recovered": int(ok.sum()), "n": int(len(ok)),
                "median_recovery_wingbeats": float(np.nanmedian(wb)) if ok.any() else None,
                "failures_total": int(summ["failures_total"]),
                "rate_by_bin": [None if np.isnan(r) else float(r) for r in rate],
                "count_by_bin": count.tolist(), "folder": str(where)})
    files = {"json": str(write_json_atomic(out / "basin.json", result)),
             "table": str(write_text_atomic(out / "table.md",
                                            "\n".join(basin_table(result)) + "\n"))}
    from mfi import plotting  # lazy: start-up time

    files["figure"] = str(plotting.save(basin_figure(result), out / "basin.png"))
    return result | {"files": files}


def basin_table(result: dict) -> list[str]:
    """Markdown: per run the success, the median and the success rate per angle bin."""
    e = result["edges_deg"]
    bins = [f"{e[i]:.0f}–{e[i + 1]:.0f}°" for i in range(len(e) - 1)]
    lines = ["| controller | starts | recovered | median [wingbeats] | " + " | ".join(bins) + " |",
             "|---|---|---|---|" + "---|" * len(bins)]
    for r in result["runs"]:
        med = "–" if r["median_recovery_wingbeats"] is None else \
            f"{r['median_recovery_wingbeats']:.0f}"
        cells = ["–" if v is None else f"{v * 100:.0f}" for v in r["rate_by_bin"]]
        lines.append(f"| `{r['label']}` | {'moving, spinning' if r['moving'] else 'at rest'} | "
                     f"{r['recovered']} of {r['n']} ({r['success_rate'] * 100:.1f} %) | {med} | "
                     + " | ".join(cells) + " |")
    return lines


def basin_figure(result: dict):
    """Success rate [%] against the angle from upright, one line per controller; at rest and
    moving and spinning side by side (:func:`mfi.plotting.basin_study_figure`)."""
    from mfi.plotting import basin_study_figure  # lazy: start-up time

    return basin_study_figure(result)
